"""The one sample type every reader returns, and the protocol a dataset follows.

Convention
----------
Images are (H, W, 3) uint8 RGB. Depth is planar z in metres, float32, ``0`` = missing
(``depth_raw_m``: what the sensor returned; ``depth_gt_m``: ground truth, ``0`` = no
ground truth at that pixel). Normals are unit vectors in the OpenCV camera frame
(x right, y down, z forward) oriented toward the camera, NaN where unknown. Masks are
(N, H, W) bool, one per instance; ``labels`` are category ids of the dataset's
``categories`` (id ``0`` is background and never labels an instance).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame, validate_depth_m, validate_rgb
from transgrasp.core.instances import Instances

__all__ = [
    "Dataset",
    "Sample",
    "boxes_from_masks",
    "edge_map_from_masks",
    "instances_from_id_image",
    "instances_from_masks",
    "masks_from_binary",
]


@dataclass(frozen=True)
class Sample:
    """One annotated RGB-D (or RGB-only) image, in SI units.

    Attributes:
        sample_id: unique id within its dataset (e.g. ``"000012"`` or ``"scene3/41/D435"``).
        rgb: (H, W, 3) uint8.
        depth_raw_m: (H, W) float32 metres from the sensor, 0 = missing; None if the dataset has none.
        depth_gt_m: (H, W) float32 metres ground truth, 0 = no ground truth; None if absent.
        normals_gt: (H, W, 3) float32 unit camera-frame normals toward the camera, NaN = unknown.
        intrinsics: camera intrinsics of the images, None for RGB-only datasets (COCO, Trans10K).
        masks: (N, H, W) bool instance masks.
        labels: (N,) int64 category ids (keys of the dataset's ``categories``).
        object_ids: (N,) int64 ids of the instances in the source (instance-image value, COCO
            annotation id, GraspNet object index, ...).
        label_names: N category names.
        transparent: (N,) bool, whether each instance is transparent (glass, clear plastic).
        iscrowd: (N,) bool COCO crowd flags (ignored regions in AP).
        meta: everything else the source provides (poses, scene info, file paths).
    """

    sample_id: str
    rgb: np.ndarray
    depth_raw_m: np.ndarray | None
    depth_gt_m: np.ndarray | None
    normals_gt: np.ndarray | None
    intrinsics: CameraIntrinsics | None
    masks: np.ndarray
    labels: np.ndarray
    object_ids: np.ndarray
    label_names: tuple[str, ...]
    transparent: np.ndarray
    iscrowd: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"sample {self.sample_id!r}"
        rgb = validate_rgb(self.rgb, name=f"{where}: rgb")
        H, W = rgb.shape[:2]
        for name in ("depth_raw_m", "depth_gt_m"):
            depth = getattr(self, name)
            if depth is None:
                continue
            depth, _ = validate_depth_m(depth, name=f"{where}: {name}")
            if depth.shape != (H, W):
                raise InputError(f"{where}: {name} is {depth.shape[1]}x{depth.shape[0]} but rgb is {W}x{H}")
            object.__setattr__(self, name, depth)
        if self.normals_gt is not None:
            normals = np.asarray(self.normals_gt, dtype=np.float32)
            if normals.shape != (H, W, 3):
                raise InputError(f"{where}: normals_gt must be ({H}, {W}, 3), got {normals.shape}")
            object.__setattr__(self, "normals_gt", normals)
        if self.intrinsics is not None and self.intrinsics.shape != (H, W):
            raise InputError(
                f"{where}: intrinsics are for {self.intrinsics.width}x{self.intrinsics.height} but rgb is {W}x{H}"
            )
        masks = np.asarray(self.masks)
        if masks.size == 0:
            masks = np.zeros((0, H, W), dtype=bool)
        if masks.ndim != 3 or masks.shape[1:] != (H, W):
            raise InputError(f"{where}: masks must be (N, {H}, {W}), got {masks.shape}")
        masks = masks.astype(bool, copy=False)
        n = masks.shape[0]
        labels = np.asarray(self.labels, dtype=np.int64).reshape(-1)
        object_ids = np.asarray(self.object_ids, dtype=np.int64).reshape(-1)
        transparent = np.asarray(self.transparent, dtype=bool).reshape(-1)
        iscrowd = np.asarray(self.iscrowd, dtype=bool).reshape(-1)
        if iscrowd.size == 0 and n:
            iscrowd = np.zeros(n, dtype=bool)
        names = tuple(str(s) for s in self.label_names)
        for name, size in (("labels", labels.size), ("object_ids", object_ids.size), ("label_names", len(names)),
                           ("transparent", transparent.size), ("iscrowd", iscrowd.size)):
            if size != n:
                raise InputError(f"{where}: {name} has {size} entries but there are {n} masks")
        if n and labels.min() <= 0:
            raise InputError(f"{where}: category id 0 is background; instance labels must be >= 1")
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "masks", masks)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "object_ids", object_ids)
        object.__setattr__(self, "label_names", names)
        object.__setattr__(self, "transparent", transparent)
        object.__setattr__(self, "iscrowd", iscrowd)

    def __len__(self) -> int:
        return int(self.masks.shape[0])

    @property
    def image_size(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.rgb.shape[0]), int(self.rgb.shape[1]))

    @property
    def boxes(self) -> np.ndarray:
        """(N, 4) float32 ``[x1, y1, x2, y2]`` pixels, tight around each mask (x2, y2 exclusive)."""
        return boxes_from_masks(self.masks)

    @property
    def transparent_mask(self) -> np.ndarray:
        """(H, W) bool union of the transparent instances' masks."""
        if not self.transparent.any():
            return np.zeros(self.image_size, dtype=bool)
        return np.any(self.masks[self.transparent], axis=0)

    def instance_image(self) -> np.ndarray:
        """(H, W) uint16: instance ``i`` painted as ``object_ids[i]`` (later instances on top), 0 = none."""
        out = np.zeros(self.image_size, dtype=np.uint16)
        for i in range(len(self)):
            out[self.masks[i]] = self.object_ids[i]
        return out

    def to_frame(self, depth: Literal["raw", "gt"] = "raw") -> RGBDFrame:
        """The sample as an :class:`RGBDFrame` with raw or ground-truth depth."""
        if depth not in ("raw", "gt"):
            raise InputError(f"depth must be 'raw' or 'gt', got {depth!r}")
        depth_m = self.depth_raw_m if depth == "raw" else self.depth_gt_m
        if depth_m is None:
            raise InputError(f"sample {self.sample_id!r} has no {depth} depth")
        if self.intrinsics is None:
            raise InputError(f"sample {self.sample_id!r} has no intrinsics; an RGBDFrame needs them")
        return RGBDFrame(self.rgb, depth_m, self.intrinsics)

    def to_instances(self) -> Instances:
        """The ground truth as :class:`Instances` (scores 1, edge map = mask minus its 3x3 erosion)."""
        return Instances(
            boxes=self.boxes,
            labels=self.labels,
            scores=np.ones(len(self), dtype=np.float32),
            masks=self.masks,
            edge_map=edge_map_from_masks(self.masks, self.image_size),
        )


@runtime_checkable
class Dataset(Protocol):
    """What every reader offers: random access to :class:`Sample` by index."""

    @property
    def ids(self) -> list[str]:
        """Sample ids in index order."""
        ...

    @property
    def categories(self) -> dict[int, str]:
        """Category id -> name (0 = background is not listed)."""
        ...

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> Sample: ...


# ------------------------------------------------------------------ helpers
def boxes_from_masks(masks: np.ndarray) -> np.ndarray:
    """(N, H, W) bool -> (N, 4) float32 ``[x1, y1, x2, y2]`` (x2 = last column + 1); empty masks give zeros."""
    masks = np.asarray(masks, dtype=bool)
    out = np.zeros((masks.shape[0], 4), dtype=np.float32)
    for i, m in enumerate(masks):
        rows = np.flatnonzero(m.any(axis=1))
        cols = np.flatnonzero(m.any(axis=0))
        if rows.size:
            out[i] = (cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)
    return out


def instances_from_masks(masks: np.ndarray) -> Instances:
    """Known (N, H, W) bool masks as :class:`Instances` — label 1, score 1, their boxes and contour edge map — the
    form a ground-truth or user-given segmentation enters the pipeline in."""
    masks = np.asarray(masks, dtype=bool)
    n = masks.shape[0]
    edge = edge_map_from_masks(masks, masks.shape[1:])
    return Instances(boxes_from_masks(masks), np.ones(n), np.ones(n), masks, edge)


def edge_map_from_masks(masks: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """(H, W) float32 in {0, 1}: union over instances of ``mask - erode(mask, 3x3)`` (the 1-pixel inner contour)."""
    from scipy.ndimage import binary_erosion

    edge = np.zeros(image_size, dtype=bool)
    for m in np.asarray(masks, dtype=bool):
        edge |= m & ~binary_erosion(m, structure=np.ones((3, 3), bool), border_value=0)
    return edge.astype(np.float32)


def instances_from_id_image(
    id_image: np.ndarray, ids: Sequence[int] | None = None, min_area_px: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Split an (H, W) integer id image into ``(masks (N,H,W) bool, ids (N,) int64)``.

    ``0`` is background. With ``ids`` given, exactly those ids (in that order) are
    returned, each possibly empty; otherwise every id present with at least
    ``min_area_px`` pixels, sorted.
    """
    id_image = np.asarray(id_image)
    if id_image.ndim != 2:
        raise InputError(f"an instance id image must be (H, W), got shape {id_image.shape}")
    if ids is None:
        values, counts = np.unique(id_image, return_counts=True)
        keep = (values != 0) & (counts >= min_area_px)
        ids_arr = values[keep].astype(np.int64)
    else:
        ids_arr = np.asarray(list(ids), dtype=np.int64)
    masks = id_image[None] == ids_arr[:, None, None] if ids_arr.size else np.zeros((0, *id_image.shape), bool)
    return masks.astype(bool), ids_arr


def masks_from_binary(mask: np.ndarray, min_area_px: int = 1, connectivity: int = 8) -> np.ndarray:
    """Instances of a binary (semantic) mask by connected components: (N, H, W) bool, largest first."""
    from scipy.ndimage import label

    mask = np.asarray(mask, dtype=bool)
    structure = np.ones((3, 3), bool) if connectivity == 8 else None
    comp, n = label(mask, structure=structure)
    if n == 0:
        return np.zeros((0, *mask.shape), dtype=bool)
    areas = np.bincount(comp.ravel(), minlength=n + 1)[1:]
    order = [i + 1 for i in np.argsort(-areas, kind="stable") if areas[i] >= min_area_px]
    if not order:
        return np.zeros((0, *mask.shape), dtype=bool)
    return comp[None] == np.asarray(order)[:, None, None]


def require_dir(path: str | Path, what: str, layout: str) -> Path:
    """``path`` as a Path if it is a folder; otherwise an InputError naming the expected layout."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"{what} folder not found: {path}\nexpected layout:\n{layout}")
    return path


def require_file(path: Path, what: str, layout: str) -> Path:
    if not path.is_file():
        raise InputError(f"{what} file not found: {path}\nexpected layout:\n{layout}")
    return path


def check_index(index: int, n: int, name: str) -> int:
    if not isinstance(index, (int, np.integer)):
        raise InputError(f"{name} is indexed by int, got {type(index).__name__}")
    i = int(index)
    if i < 0:
        i += n
    if not 0 <= i < n:
        raise IndexError(f"{name}: index {index} out of range for {n} samples")
    return i


def category_lookup(categories: Mapping[int, str]) -> dict[str, int]:
    return {name: cid for cid, name in categories.items()}
