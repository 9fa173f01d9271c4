"""Real RGB-D captures for evaluation: one sample type for every real layout, and :func:`load_real`.

Layouts :func:`load_real` recognises (see ``shared/real/README.md`` for the public sources)::

    Tracebot (RealSense D435)   ROOT/groundtruth_handeye.txt, ROOT/objects/objects.yaml, ROOT/scenes/NNN/...
                                (ROOT, or one scene ROOT/scenes/NNN)      -> transgrasp.datasets.tracebot
    ClearGrasp real             FOLDER/camera_intrinsics.yaml, FOLDER/<k>-transparent-rgb-img.jpg, ...
                                                                           -> transgrasp.datasets.cleargrasp
    plain RGB-D folder          FOLDER/image.png (or rgb.png, color.png), FOLDER/depth.png (uint16 mm),
                                FOLDER/camera_intrinsics.yaml (fx fy cx cy xres yres)

Convention
----------
Everything in a :class:`RealSample` is in SI units in the OpenCV camera frame ``"cam"`` (x right,
y down, z forward, metres; pixel centres at integer coordinates). ``frame.depth_m`` is the raw sensor
depth (planar z, 0 = missing); ``depth_gt_m`` is the true depth where it is known and 0 elsewhere.
These frames are for evaluation only: nothing may be trained or tuned on them.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.core.io import read_depth_png, read_rgb
from transgrasp.core.transform import RigidTransform
from transgrasp.geometry import TablePlane

__all__ = ["ObjectTruth", "RealFrames", "RealSample", "load_real", "read_sources_line"]

PLAIN_LAYOUT = "FOLDER/image.png (or rgb.png, color.png), FOLDER/depth.png (uint16 mm, 0 = missing), " \
    "FOLDER/camera_intrinsics.yaml (fx fy cx cy xres yres)"
REAL_LAYOUTS = (
    "a Tracebot root (groundtruth_handeye.txt, objects/objects.yaml, scenes/NNN/) or one of its scenes "
    "(scenes/NNN with associations.txt, poses.yaml); a ClearGrasp real folder (camera_intrinsics.yaml, "
    "<k>-transparent-rgb-img.jpg, <k>-transparent-depth-img.exr, <k>-opaque-depth-img.exr, <k>-mask.png); "
    f"or a plain RGB-D folder ({PLAIN_LAYOUT})"
)
"""The known layouts in one line (error messages name them)."""

CLEARGRASP_SOURCE = "ClearGrasp real D415 capture (Sajjan et al. 2020), GitHub gajdosech2/cleargrasp, " \
    "data/sample_dataset/my-val/d415"
_RGB_NAMES = ("image.png", "rgb.png", "color.png", "image.jpg", "rgb.jpg", "color.jpg")


@dataclass(frozen=True)
class ObjectTruth:
    """What is known about one true object; every field but ``name`` may be None (unknown).

    Attributes:
        name: the object's name in its dataset (e.g. ``"003_container"``).
        T_cam_obj: the object's pose, from ``"obj"`` (its mesh frame) to ``"cam"``.
        axis_cam: (3,) unit symmetry axis in the camera frame, pointing up, away from the bench.
        centre_cam: (3,) metres, the point on the axis at mid-height (camera frame).
        radius_m: the wall's outer radius (median over the height, see the reader for how).
        height_m: extent along the axis, metres.
        radius_profile_m: (K, 2) ``[height above the bottom along the axis, outer radius]`` metres, or None.
    """

    name: str
    T_cam_obj: RigidTransform | None = None
    axis_cam: np.ndarray | None = None
    centre_cam: np.ndarray | None = None
    radius_m: float | None = None
    height_m: float | None = None
    radius_profile_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.T_cam_obj is not None and (self.T_cam_obj.from_frame != "obj" or self.T_cam_obj.to_frame != "cam"):
            raise InputError(f"T_cam_obj must map 'obj' to 'cam', got {self.T_cam_obj.name}")
        if self.axis_cam is not None:
            a = np.asarray(self.axis_cam, dtype=np.float64).reshape(3)
            object.__setattr__(self, "axis_cam", a / np.linalg.norm(a))
        if self.centre_cam is not None:
            object.__setattr__(self, "centre_cam", np.asarray(self.centre_cam, dtype=np.float64).reshape(3))

    @property
    def diameter_m(self) -> float | None:
        return None if self.radius_m is None else 2.0 * self.radius_m

    def diameter_at(self, point_cam: np.ndarray) -> float | None:
        """The outer diameter at the height (along the axis) of ``point_cam``; the median diameter without a
        profile or off the profile's ends."""
        if self.radius_profile_m is None or self.axis_cam is None or self.centre_cam is None or self.height_m is None:
            return self.diameter_m
        h = float((np.asarray(point_cam, float) - self.centre_cam) @ self.axis_cam) + self.height_m / 2
        prof = self.radius_profile_m
        if not prof[0, 0] <= h <= prof[-1, 0]:
            return self.diameter_m
        return 2.0 * float(np.interp(h, prof[:, 0], prof[:, 1]))

    def to_dict(self) -> dict[str, Any]:
        def vec(v: np.ndarray | None) -> list[float] | None:
            return None if v is None else [float(x) for x in v]

        return {
            "name": self.name,
            "T_cam_obj": None if self.T_cam_obj is None else self.T_cam_obj.to_dict(),
            "axis_cam": vec(self.axis_cam),
            "centre_cam_m": vec(self.centre_cam),
            "radius_m": self.radius_m,
            "height_m": self.height_m,
        }


@dataclass(frozen=True)
class RealSample:
    """One real frame with whatever truth its layout has.

    Attributes:
        name: unique id, e.g. ``"tracebot_d435/001/000005"``.
        frame: the raw observation (depth in metres as the sensor gave it, 0 = missing).
        masks: (N, H, W) bool true instance masks (modal); N = 0 when the layout has none.
        object_names: N names.
        depth_gt_m: (H, W) float32 true depth, metres, 0 where not known; None when no truth at all.
        truths: N :class:`ObjectTruth` (pose, axis, size; fields None when unknown).
        support_plane: the true bench plane in the camera frame, when it can be derived.
        source: the public source to cite for this frame.
        meta: file paths and layout facts.
    """

    name: str
    frame: RGBDFrame
    masks: np.ndarray
    object_names: tuple[str, ...]
    depth_gt_m: np.ndarray | None = None
    truths: tuple[ObjectTruth, ...] = ()
    support_plane: TablePlane | None = None
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        H, W = self.frame.shape
        masks = np.asarray(self.masks)
        if masks.size == 0:
            masks = np.zeros((0, H, W), bool)
        if masks.ndim != 3 or masks.shape[1:] != (H, W) or masks.dtype != bool:
            raise InputError(f"{self.name}: masks must be (N, {H}, {W}) bool, got {masks.shape} {masks.dtype}")
        names = tuple(str(n) for n in self.object_names)
        truths = self.truths or tuple(ObjectTruth(n) for n in names)
        if len(names) != masks.shape[0] or len(truths) != masks.shape[0]:
            raise InputError(
                f"{self.name}: {masks.shape[0]} masks but {len(names)} names and {len(truths)} truths"
            )
        if self.depth_gt_m is not None:
            gt = np.asarray(self.depth_gt_m, dtype=np.float32)
            if gt.shape != (H, W) or not np.all(np.isfinite(gt)) or (gt < 0).any():
                raise InputError(f"{self.name}: depth_gt_m must be finite (H, W) = ({H}, {W}) metres >= 0")
            object.__setattr__(self, "depth_gt_m", gt)
        object.__setattr__(self, "masks", masks)
        object.__setattr__(self, "object_names", names)
        object.__setattr__(self, "truths", truths)

    def __len__(self) -> int:
        return int(self.masks.shape[0])

    @property
    def T_cam_obj(self) -> tuple[RigidTransform | None, ...]:
        """Each object's pose (``"obj"`` → ``"cam"``), None where unknown."""
        return tuple(t.T_cam_obj for t in self.truths)

    def to_instances(self) -> Instances:
        """The true masks as :class:`Instances` (label 1, score 1), the form the pipeline takes them in."""
        from transgrasp.datasets.sample import instances_from_masks

        return instances_from_masks(self.masks)


class RealFrames(Sequence[RealSample]):
    """The frames of one real layout, read (and their truth rendered) when indexed; nothing is cached."""

    def __init__(self, names: Sequence[str], load: Callable[[int], RealSample], layout: str, source: str) -> None:
        self.names = list(names)
        self._load = load
        self.layout = layout
        self.source = source

    def __len__(self) -> int:
        return len(self.names)

    @overload
    def __getitem__(self, index: int) -> RealSample: ...
    @overload
    def __getitem__(self, index: slice) -> list[RealSample]: ...
    def __getitem__(self, index: int | slice) -> RealSample | list[RealSample]:
        if isinstance(index, slice):
            return [self[i] for i in range(len(self))[index]]
        n = len(self)
        i = int(index) + n if int(index) < 0 else int(index)
        if not 0 <= i < n:
            raise IndexError(f"frame {index} out of range for {n} frames")
        return self._load(i)

    def subset(self, indices: Sequence[int]) -> RealFrames:
        """The frames at ``indices`` (in that order), still read lazily."""
        idx = [int(i) for i in indices]
        return RealFrames([self.names[i] for i in idx], lambda k: self._load(idx[k]), self.layout, self.source)


def read_sources_line(path: Path) -> str | None:
    """The "Sources" paragraph of a ``README.md`` at ``path`` or up to two folders above it, if any."""
    for folder in (path, *list(path.resolve().parents)[:2]):
        readme = folder / "README.md"
        if readme.is_file():
            m = re.search(r"^Sources.*?(?:\n\s*\n|\Z)", readme.read_text(errors="replace"), re.M | re.S)
            if m:
                return " ".join(m.group(0).split())
    return None


# ------------------------------------------------------------------ layouts
def _is_tracebot_root(path: Path) -> bool:
    return (path / "scenes").is_dir() and (path / "objects" / "objects.yaml").is_file()


def _is_tracebot_scene(path: Path) -> bool:
    return (path / "poses.yaml").is_file() and (path / "associations.txt").is_file()


def _is_cleargrasp(path: Path) -> bool:
    return any(path.glob("*-transparent-rgb-img.jpg")) or any(path.glob("*/*-transparent-rgb-img.jpg"))


def _plain_rgb(path: Path) -> Path | None:
    return next((path / n for n in _RGB_NAMES if (path / n).is_file()), None)


def load_real(path: str | Path, scene: str | None = None) -> RealFrames:
    """The real frames under ``path``, whichever of the known layouts it is (see the module docstring).

    Args:
        path: a Tracebot root or scene folder, a ClearGrasp real folder, or a plain RGB-D folder.
        scene: Tracebot only: the scene to read (``"001"``); default all.

    Raises:
        InputError: the folder is missing or is none of the known layouts (the message lists them).
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"real data folder not found: {path}; give {REAL_LAYOUTS}")
    if _is_tracebot_root(path) or (_is_tracebot_scene(path) and _is_tracebot_root(path.parent.parent)):
        from transgrasp.datasets.tracebot import TracebotDataset

        if _is_tracebot_root(path):
            ds = TracebotDataset(path, scenes=None if scene is None else [scene])
        else:
            if scene is not None and scene != path.name:
                raise InputError(f"{path} is scene {path.name}, not {scene}; drop --scene or give the root")
            ds = TracebotDataset(path.parent.parent, scenes=[path.name])
        return RealFrames(ds.ids, ds.__getitem__, "tracebot", ds.source)
    if scene is not None:
        raise InputError(f"a scene ({scene}) can only be chosen in a Tracebot root; {path} is not one")
    if _is_cleargrasp(path):
        return _cleargrasp_frames(path)
    if _plain_rgb(path) is not None and (path / "depth.png").is_file():
        return _plain_frames(path)
    raise InputError(f"{path} is not a known real layout; expected {REAL_LAYOUTS}")


def _cleargrasp_frames(path: Path) -> RealFrames:
    from transgrasp.datasets.cleargrasp import ClearGraspRealDataset

    ds = ClearGraspRealDataset(path)
    prefix = path.resolve().name

    def load(i: int) -> RealSample:
        s = ds[i]
        assert s.intrinsics is not None and s.depth_raw_m is not None  # the ClearGrasp real reader gives both
        inside = s.masks.any(axis=0)
        gt = None if s.depth_gt_m is None else np.where(inside, s.depth_gt_m, 0.0).astype(np.float32)
        return RealSample(
            name=f"{prefix}/{s.sample_id}",
            frame=RGBDFrame(s.rgb, s.depth_raw_m, s.intrinsics),
            masks=s.masks,
            object_names=s.label_names,
            depth_gt_m=gt,
            source=CLEARGRASP_SOURCE,
            meta={**s.meta, "layout": "cleargrasp-real", "depth_gt": "opaque-depth-img.exr inside the mask"},
        )

    return RealFrames([f"{prefix}/{sid}" for sid in ds.ids], load, "cleargrasp-real", CLEARGRASP_SOURCE)


def _plain_frames(path: Path) -> RealFrames:
    rgb_path = _plain_rgb(path)
    assert rgb_path is not None  # checked by the caller
    intr_path = path / "camera_intrinsics.yaml"
    if not intr_path.is_file():
        raise InputError(f"{path}: no camera_intrinsics.yaml; a plain RGB-D folder needs {PLAIN_LAYOUT}")
    source = read_sources_line(path) or f"plain RGB-D folder {path}"
    name = path.resolve().name

    def load(i: int) -> RealSample:
        rgb = read_rgb(rgb_path)
        depth = read_depth_png(path / "depth.png", depth_scale=1000.0)
        H, W = depth.shape
        intr = CameraIntrinsics.from_cleargrasp_yaml(intr_path, width=W, height=H)
        return RealSample(
            name=name,
            frame=RGBDFrame(rgb, depth, intr),
            masks=np.zeros((0, H, W), bool),
            object_names=(),
            source=source,
            meta={"layout": "plain", "rgb": str(rgb_path), "depth": str(path / "depth.png"), "truth": "none"},
        )

    return RealFrames([name], load, "plain", source)
