"""TransCG (Fang et al. 2022) reader.

Layout::

    ROOT/metadata.json                               {"total_scenes", "perspective_num", "train": [scene ids],
                                                      "test": [scene ids], "train_samples", "test_samples"}
    ROOT/camera_intrinsics/camIntrinsics-D435.npy    3x3 K at 1280x720 (and camIntrinsics-L515.npy)
    ROOT/scene<N>/metadata.json                      {"type", "split", "D435_valid_perspective_list",
                                                      "L515_valid_perspective_list"}
    ROOT/scene<N>/<P>/rgb<c>.png                     c = 1 (D435) or 2 (L515)
    ROOT/scene<N>/<P>/depth<c>.png                   raw depth, uint16 millimetres
    ROOT/scene<N>/<P>/depth<c>-gt.png                ground-truth depth, uint16 millimetres
    ROOT/scene<N>/<P>/depth<c>-gt-mask.png           transparent-object mask (non-zero = object)

Depth is converted at the boundary (mm -> m). Instances: every distinct non-zero value of
the mask is one instance; a binary mask is split into connected components.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, read_depth_png, read_rgb
from transgrasp.datasets.sample import Sample, check_index, masks_from_binary, require_dir, require_file

__all__ = ["TransCGDataset"]

TRANSCG_LAYOUT = """  ROOT/metadata.json, ROOT/camera_intrinsics/camIntrinsics-{D435,L515}.npy
  ROOT/scene<N>/metadata.json
  ROOT/scene<N>/<P>/rgb1.png depth1.png depth1-gt.png depth1-gt-mask.png  (1 = D435, 2 = L515; depth uint16 mm)"""

_CAMERAS = {"D435": 1, "L515": 2}


def _load_json(path: Path) -> dict[str, Any]:
    require_file(path, "TransCG metadata", TRANSCG_LAYOUT)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


class TransCGDataset:
    """TransCG scenes as :class:`Sample` objects.

    Args:
        root: the TransCG folder.
        split: ``"train"`` or ``"test"`` (scene lists of ``metadata.json``).
        camera: ``"D435"``, ``"L515"`` or ``"both"``.
        intrinsics_size: the image size the ``.npy`` matrices belong to (1280x720 in the release);
            images of another size get the intrinsics rescaled.
        depth_scale: uint16 units per metre (1000: millimetres).
    """

    def __init__(
        self,
        root: str | Path,
        split: str = "train",
        camera: str = "both",
        intrinsics_size: tuple[int, int] = (1280, 720),
        depth_scale: float = 1000.0,
        min_area_px: int = 1,
    ) -> None:
        self.root = require_dir(root, "TransCG", TRANSCG_LAYOUT)
        if split not in ("train", "test"):
            raise InputError(f"TransCG split must be 'train' or 'test', got {split!r}")
        if camera not in ("D435", "L515", "both"):
            raise InputError(f"TransCG camera must be D435, L515 or both, got {camera!r}")
        self.depth_scale = float(depth_scale)
        self.min_area_px = int(min_area_px)
        meta = _load_json(self.root / "metadata.json")
        if split not in meta:
            raise InputError(f"{self.root / 'metadata.json'} has no {split!r} scene list")
        cams = list(_CAMERAS) if camera == "both" else [camera]
        self._K: dict[str, np.ndarray] = {}
        for cam in cams:
            path = require_file(self.root / "camera_intrinsics" / f"camIntrinsics-{cam}.npy", "TransCG intrinsics",
                                TRANSCG_LAYOUT)
            self._K[cam] = np.load(path, allow_pickle=False)
        self.intrinsics_size = (int(intrinsics_size[0]), int(intrinsics_size[1]))
        self._items: list[tuple[str, Path, str, dict[str, Any]]] = []
        for scene_id in meta[split]:
            scene_dir = require_dir(self.root / f"scene{int(scene_id)}", f"TransCG scene{scene_id}", TRANSCG_LAYOUT)
            scene_meta = _load_json(scene_dir / "metadata.json")
            for cam in cams:
                for p in scene_meta.get(f"{cam}_valid_perspective_list", []):
                    info = {"scene": int(scene_id), "perspective": int(p), "camera": cam,
                            "scene_type": scene_meta.get("type")}
                    self._items.append((f"scene{int(scene_id)}/{int(p)}/{cam}", scene_dir / str(int(p)), cam, info))
        if not self._items:
            raise InputError(f"TransCG {split} split under {self.root} lists no valid perspectives for {camera}")

    @property
    def ids(self) -> list[str]:
        return [s for s, _, _, _ in self._items]

    @property
    def categories(self) -> dict[int, str]:
        return {1: "transparent"}

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "TransCGDataset")
        sid, folder, cam, info = self._items[i]
        c = _CAMERAS[cam]
        rgb = read_rgb(require_file(folder / f"rgb{c}.png", "TransCG rgb", TRANSCG_LAYOUT))
        raw = read_depth_png(require_file(folder / f"depth{c}.png", "TransCG depth", TRANSCG_LAYOUT), self.depth_scale)
        gt = read_depth_png(require_file(folder / f"depth{c}-gt.png", "TransCG GT depth", TRANSCG_LAYOUT),
                            self.depth_scale)
        mask_path = require_file(folder / f"depth{c}-gt-mask.png", "TransCG mask", TRANSCG_LAYOUT)
        mask = cv2().imread(str(mask_path), cv2().IMREAD_UNCHANGED)
        if mask is None:
            raise InputError(f"{mask_path}: cannot decode the mask (corrupted file?)")
        if mask.ndim == 3:
            mask = mask[..., 0]
        H, W = rgb.shape[:2]
        for name, arr in ((f"depth{c}.png", raw), (f"depth{c}-gt.png", gt), (mask_path.name, mask)):
            if arr.shape[:2] != (H, W):
                raise InputError(f"{folder / name} is {arr.shape[1]}x{arr.shape[0]} but rgb{c}.png is {W}x{H}")
        values = [v for v in np.unique(mask).tolist() if v != 0]
        if len(values) > 1:
            masks = np.stack([mask == v for v in values])
            keep = masks.reshape(len(values), -1).sum(axis=1) >= self.min_area_px
            masks, object_ids = masks[keep], np.asarray(values, dtype=np.int64)[keep]
        else:
            masks = masks_from_binary(mask > 0, self.min_area_px)
            object_ids = np.arange(1, masks.shape[0] + 1, dtype=np.int64)
        w0, h0 = self.intrinsics_size
        intr = CameraIntrinsics.from_K(self._K[cam], w0, h0)
        if (w0, h0) != (W, H):
            intr = intr.scaled(W, H)
        n = masks.shape[0]
        return Sample(
            sample_id=sid, rgb=rgb, depth_raw_m=raw, depth_gt_m=gt, normals_gt=None, intrinsics=intr, masks=masks,
            labels=np.ones(n, dtype=np.int64), object_ids=object_ids, label_names=("transparent",) * n,
            transparent=np.ones(n, dtype=bool), meta=info,
        )
