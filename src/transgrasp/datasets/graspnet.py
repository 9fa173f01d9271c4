"""GraspNet-1Billion (Fang et al. 2020) scene reader.

Layout::

    ROOT/scenes/scene_<NNNN>/<camera>/rgb/<FFFF>.png      camera = realsense or kinect
    ROOT/scenes/scene_<NNNN>/<camera>/depth/<FFFF>.png    uint16, depth units per metre = factor_depth
    ROOT/scenes/scene_<NNNN>/<camera>/label/<FFFF>.png    object index + 1 per pixel, 0 = background
    ROOT/scenes/scene_<NNNN>/<camera>/meta/<FFFF>.mat     intrinsic_matrix (3x3), factor_depth,
                                                          cls_indexes (object index + 1), poses (3, 4, N)

Splits follow graspnetAPI: train = scenes 0-99, test = 100-189 (seen 100-129,
similar 130-159, novel 160-189). GraspNet objects are opaque (``transparent`` False);
``Sample.object_ids`` are the object indices (label value - 1) and ``meta["T_cam_obj"]`` maps
object index -> 4x4 pose in the camera frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, depth_from_uint16, read_rgb
from transgrasp.datasets.sample import Sample, check_index, instances_from_id_image, require_dir, require_file

__all__ = ["GRASPNET_SPLITS", "GraspNetDataset"]

GRASPNET_SPLITS: dict[str, range] = {
    "train": range(0, 100),
    "test": range(100, 190),
    "test_seen": range(100, 130),
    "test_similar": range(130, 160),
    "test_novel": range(160, 190),
    "all": range(0, 190),
}
NUM_OBJECTS = 88

GRASPNET_LAYOUT = """  ROOT/scenes/scene_NNNN/{realsense,kinect}/rgb/FFFF.png, depth/FFFF.png (uint16),
  label/FFFF.png (object index + 1), meta/FFFF.mat (intrinsic_matrix, factor_depth, cls_indexes, poses)"""


class GraspNetDataset:
    """GraspNet-1Billion frames as :class:`Sample` objects (labels = object index + 1).

    Args:
        root: the dataset folder (holding ``scenes/``).
        split: a key of :data:`GRASPNET_SPLITS`; scenes missing on disk are skipped.
        scene_ids: explicit scene numbers instead of ``split`` (each must exist).
        camera: ``"realsense"`` or ``"kinect"``.
    """

    def __init__(
        self,
        root: str | Path,
        split: str = "train",
        scene_ids: list[int] | None = None,
        camera: str = "realsense",
    ) -> None:
        self.root = require_dir(root, "GraspNet-1Billion", GRASPNET_LAYOUT)
        scenes_dir = require_dir(self.root / "scenes", "GraspNet-1Billion scenes", GRASPNET_LAYOUT)
        if camera not in ("realsense", "kinect"):
            raise InputError(f"GraspNet camera must be 'realsense' or 'kinect', got {camera!r}")
        self.camera = camera
        if scene_ids is not None:
            wanted = [int(s) for s in scene_ids]
            for s in wanted:
                require_dir(scenes_dir / f"scene_{s:04d}" / camera, f"GraspNet scene {s} ({camera})", GRASPNET_LAYOUT)
        else:
            if split not in GRASPNET_SPLITS:
                raise InputError(f"GraspNet split must be one of {sorted(GRASPNET_SPLITS)}, got {split!r}")
            wanted = [s for s in GRASPNET_SPLITS[split] if (scenes_dir / f"scene_{s:04d}" / camera).is_dir()]
        self._items: list[tuple[str, Path, str]] = []
        for s in wanted:
            cam_dir = scenes_dir / f"scene_{s:04d}" / camera
            for rgb in sorted((cam_dir / "rgb").glob("*.png")):
                self._items.append((f"scene_{s:04d}/{camera}/{rgb.stem}", cam_dir, rgb.stem))
        if not self._items:
            raise InputError(f"no {camera} frames for GraspNet {split if scene_ids is None else scene_ids} "
                             f"under {scenes_dir}\nexpected layout:\n{GRASPNET_LAYOUT}")

    @property
    def ids(self) -> list[str]:
        return [s for s, _, _ in self._items]

    @property
    def categories(self) -> dict[int, str]:
        return {i + 1: f"object_{i:03d}" for i in range(NUM_OBJECTS)}

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index: int) -> Sample:
        from scipy.io import loadmat

        i = check_index(index, len(self), "GraspNetDataset")
        sid, cam_dir, frame = self._items[i]
        rgb = read_rgb(cam_dir / "rgb" / f"{frame}.png")
        H, W = rgb.shape[:2]
        meta_path = require_file(cam_dir / "meta" / f"{frame}.mat", "GraspNet meta", GRASPNET_LAYOUT)
        try:
            mat = loadmat(str(meta_path))
        except Exception as exc:  # scipy raises several types for a damaged .mat
            raise InputError(f"{meta_path}: cannot read as a MATLAB .mat file ({exc})") from exc
        missing = [k for k in ("intrinsic_matrix", "factor_depth", "cls_indexes", "poses") if k not in mat]
        if missing:
            raise InputError(f"{meta_path}: missing {missing}\nexpected layout:\n{GRASPNET_LAYOUT}")
        factor = float(np.asarray(mat["factor_depth"]).reshape(-1)[0])
        depth_path = require_file(cam_dir / "depth" / f"{frame}.png", "GraspNet depth", GRASPNET_LAYOUT)
        raw_units = cv2().imread(str(depth_path), cv2().IMREAD_UNCHANGED)
        if raw_units is None or raw_units.ndim != 2:
            raise InputError(f"{depth_path}: cannot decode as a single-channel depth PNG")
        depth = depth_from_uint16(raw_units, factor)
        label_path = require_file(cam_dir / "label" / f"{frame}.png", "GraspNet label", GRASPNET_LAYOUT)
        label = cv2().imread(str(label_path), cv2().IMREAD_UNCHANGED)
        if label is None or label.ndim != 2:
            raise InputError(f"{label_path}: cannot decode as a single-channel label PNG")
        for p, arr in ((depth_path, depth), (label_path, label)):
            if arr.shape != (H, W):
                raise InputError(f"{p} is {arr.shape[1]}x{arr.shape[0]} but the rgb is {W}x{H}")
        cls = np.asarray(mat["cls_indexes"]).reshape(-1).astype(np.int64)
        poses = np.asarray(mat["poses"], dtype=np.float64).reshape(3, 4, -1)
        if poses.shape[2] != cls.size:
            raise InputError(f"{meta_path}: {cls.size} cls_indexes but {poses.shape[2]} poses")
        masks, ids = instances_from_id_image(label)
        unknown = sorted(set(ids.tolist()) - set(cls.tolist()))
        if unknown:
            raise InputError(f"{label_path} has object values {unknown} not in {meta_path.name} cls_indexes")
        T = {}
        for k, c in enumerate(cls):
            M = np.eye(4)
            M[:3] = poses[:, :, k]
            T[int(c) - 1] = M
        intr = CameraIntrinsics.from_K(mat["intrinsic_matrix"], W, H)
        n = ids.size
        return Sample(
            sample_id=sid, rgb=rgb, depth_raw_m=depth, depth_gt_m=None, normals_gt=None, intrinsics=intr,
            masks=masks, labels=ids, object_ids=ids - 1,
            label_names=tuple(f"object_{int(c) - 1:03d}" for c in ids), transparent=np.zeros(n, dtype=bool),
            meta={"factor_depth": factor, "T_cam_obj": T, "frame": frame, "folder": str(cam_dir)},
        )
