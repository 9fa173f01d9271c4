"""One real RGB-D frame with what is known to be true about it, for every real layout.

:class:`RealSample` (the frame, true masks, depth, per-object truth, bench plane, source),
:class:`ObjectTruth` (one object's pose, axis and size, each possibly unknown) and :class:`RealFrames`
(a layout's frames, read when indexed). The readers (:func:`transgrasp.datasets.real.load_real`,
:mod:`transgrasp.datasets.tracebot`) build them.

Convention
----------
Everything in a :class:`RealSample` is in SI units in the OpenCV camera frame ``"cam"`` (x right,
y down, z forward, metres; pixel centres at integer coordinates). ``frame.depth_m`` is the raw sensor
depth (planar z, 0 = missing); ``depth_gt_m`` is the true depth where it is known and 0 elsewhere.
These frames are for evaluation only: nothing may be trained or tuned on them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.core.transform import RigidTransform
from transgrasp.geometry import TablePlane

__all__ = ["ObjectTruth", "RealFrames", "RealSample"]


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
