"""ClearGrasp (Sajjan et al. 2020) readers: real captures and synthetic renders.

Real layout (``cleargrasp-dataset-test-val/real-{test,val}/{d415,d435}/``)::

    FOLDER/camera_intrinsics.yaml                 fx fy cx cy xres yres
    FOLDER/<k>-transparent-rgb-img.jpg            RGB with the transparent objects
    FOLDER/<k>-transparent-depth-img.exr          raw sensor depth (metres, float EXR)
    FOLDER/<k>-opaque-depth-img.exr               depth of the same scene with painted objects (ground truth)
    FOLDER/<k>-mask.png                           transparent-object mask (non-zero = object)

Synthetic layout (``cleargrasp-dataset-train/<object>-train/`` and ``synthetic-{val,test}/<object>-{val,test}``)::

    FOLDER/rgb-imgs/<k>-rgb.jpg
    FOLDER/depth-imgs-rectified/<k>-depth-rectified.exr      planar depth, metres
    FOLDER/segmentation-masks/<k>-segmentation-mask.png      non-zero = transparent object
    FOLDER/json-files/<k>-masks.json                         camera field of view, image size, per-instance poses
    FOLDER/variant-masks/<k>-variantMasks.exr                (optional) per-instance pixel values

Instances: real masks are split into connected components; synthetic ones use the
variant mask's per-instance values (keys of ``masks_and_poses_by_pixel_value``) when the
file is there, else connected components. ClearGrasp's surface normals are not read
(their camera-frame convention is not documented in the release); ``normals_gt`` is None.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, read_depth_exr, read_rgb
from transgrasp.datasets.sample import Sample, check_index, masks_from_binary, require_dir, require_file

__all__ = ["ClearGraspRealDataset", "ClearGraspSyntheticDataset", "cleargrasp_synthetic_intrinsics"]

REAL_LAYOUT = """  FOLDER/camera_intrinsics.yaml
  FOLDER/<k>-transparent-rgb-img.jpg, <k>-transparent-depth-img.exr, <k>-opaque-depth-img.exr, <k>-mask.png
  (FOLDER = real-test/d415, real-val/d435, ...; a parent of such folders works too)"""
SYN_LAYOUT = """  FOLDER/rgb-imgs/<k>-rgb.jpg
  FOLDER/depth-imgs-rectified/<k>-depth-rectified.exr
  FOLDER/segmentation-masks/<k>-segmentation-mask.png
  FOLDER/json-files/<k>-masks.json
  (FOLDER = <object>-train, <object>-val, ...; a parent of such folders works too)"""

CATEGORIES = {1: "transparent"}


def _read_mask(path: Path) -> np.ndarray:
    img = cv2().imread(str(path), cv2().IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{path}: cannot decode the mask (corrupted file?)")
    if img.ndim == 3:
        img = img.max(axis=2)
    return img > 0


def _check_size(name: Path, arr: np.ndarray, shape: tuple[int, ...]) -> None:
    if arr.shape[:2] != shape:
        raise InputError(f"{name} is {arr.shape[1]}x{arr.shape[0]} but the RGB image is {shape[1]}x{shape[0]}")


def _find_folders(root: Path, marker: str, layout: str, what: str) -> list[Path]:
    """``root`` itself if it holds ``marker``, else its descendants (2 levels) that do."""
    if (root / marker).exists():
        return [root]
    found = sorted(p.parent for p in root.glob(f"*/{marker}")) + sorted(p.parent for p in root.glob(f"*/*/{marker}"))
    if not found:
        raise InputError(f"no {what} folder (with {marker}) under {root}\nexpected layout:\n{layout}")
    return found


def _sample(
    sid: str,
    rgb: np.ndarray,
    raw: np.ndarray | None,
    gt: np.ndarray,
    intr: CameraIntrinsics,
    masks: np.ndarray,
    meta: dict[str, Any],
    object_ids: np.ndarray | None = None,
) -> Sample:
    n = masks.shape[0]
    return Sample(
        sample_id=sid,
        rgb=rgb,
        depth_raw_m=raw,
        depth_gt_m=gt,
        normals_gt=None,
        intrinsics=intr,
        masks=masks,
        labels=np.ones(n, dtype=np.int64),
        object_ids=object_ids if object_ids is not None else np.arange(1, n + 1, dtype=np.int64),
        label_names=("transparent",) * n,
        transparent=np.ones(n, dtype=bool),
        meta=meta,
    )


class _ClearGraspFolders:
    """What both ClearGrasp readers share: samples found as ``(sample_id, folder, file key)`` items."""

    root: Path
    _items: list[tuple[str, Path, str]]

    def _index(self, marker: str, pattern: str, suffix: str, layout: str, what: str) -> None:
        """Index every ``pattern`` file (key = its name less ``suffix``) in the folders that hold ``marker``."""
        self._items = []
        for folder in _find_folders(self.root, marker, layout, what):
            rel = folder.relative_to(self.root).as_posix()
            for img in sorted(folder.glob(pattern)):
                key = img.name[: -len(suffix)]
                self._items.append((f"{rel}/{key}" if rel != "." else key, folder, key))
        if not self._items:
            raise InputError(f"no {pattern} under {self.root}\nexpected layout:\n{layout}")

    @property
    def ids(self) -> list[str]:
        return [s for s, _, _ in self._items]

    @property
    def categories(self) -> dict[int, str]:
        return dict(CATEGORIES)

    def __len__(self) -> int:
        return len(self._items)


class ClearGraspRealDataset(_ClearGraspFolders):
    """ClearGrasp real captures: raw depth = transparent-scene depth, GT = opaque-scene depth."""

    def __init__(self, root: str | Path, min_area_px: int = 1) -> None:
        self.root = require_dir(root, "ClearGrasp real", REAL_LAYOUT)
        self.min_area_px = int(min_area_px)
        self._index(
            "camera_intrinsics.yaml",
            "*-transparent-rgb-img.jpg",
            "-transparent-rgb-img.jpg",
            REAL_LAYOUT,
            "ClearGrasp real",
        )

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "ClearGraspRealDataset")
        sid, folder, key = self._items[i]
        paths = {
            s: require_file(folder / f"{key}-{s}", "ClearGrasp real", REAL_LAYOUT)
            for s in ("transparent-rgb-img.jpg", "transparent-depth-img.exr", "opaque-depth-img.exr", "mask.png")
        }
        rgb = read_rgb(paths["transparent-rgb-img.jpg"])
        shape = rgb.shape[:2]
        raw = read_depth_exr(paths["transparent-depth-img.exr"])
        gt = read_depth_exr(paths["opaque-depth-img.exr"])
        mask = _read_mask(paths["mask.png"])
        for p, arr in (
            (paths["transparent-depth-img.exr"], raw),
            (paths["opaque-depth-img.exr"], gt),
            (paths["mask.png"], mask),
        ):
            _check_size(p, arr, shape)
        intr = CameraIntrinsics.from_cleargrasp_yaml(folder / "camera_intrinsics.yaml", width=shape[1], height=shape[0])
        meta = {"folder": str(folder), "key": key}
        return _sample(sid, rgb, raw, gt, intr, masks_from_binary(mask, self.min_area_px), meta)


def cleargrasp_synthetic_intrinsics(info: dict[str, Any], width: int, height: int) -> CameraIntrinsics:
    """Intrinsics from a ClearGrasp ``*-masks.json``: ``camera.field_of_view`` (rad) at ``image`` size, rescaled.

    ``fx = (W / 2) / tan(fov_x / 2)``; the principal point is the image centre ``((W - 1) / 2, (H - 1) / 2)``
    (pixel centres at integers).
    """
    try:
        fov = info["camera"]["field_of_view"]
        fov_x, fov_y = float(fov["x_axis_rads"]), float(fov["y_axis_rads"])
        W0, H0 = int(info["image"]["width_px"]), int(info["image"]["height_px"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"ClearGrasp json lacks camera.field_of_view or image size ({exc})") from exc
    intr = CameraIntrinsics(
        fx=(W0 / 2) / math.tan(fov_x / 2),
        fy=(H0 / 2) / math.tan(fov_y / 2),
        cx=(W0 - 1) / 2,
        cy=(H0 - 1) / 2,
        width=W0,
        height=H0,
    )
    return intr if (width, height) == (W0, H0) else intr.scaled(width, height)


class ClearGraspSyntheticDataset(_ClearGraspFolders):
    """ClearGrasp synthetic renders.

    Args:
        root: an object folder or a parent of several.
        raw_from_gt: synthesise raw depth as the GT with the transparent pixels removed (the protocol
            TransCG's authors use for this set); otherwise ``depth_raw_m`` is None.
    """

    def __init__(self, root: str | Path, raw_from_gt: bool = True, min_area_px: int = 1) -> None:
        self.root = require_dir(root, "ClearGrasp synthetic", SYN_LAYOUT)
        self.raw_from_gt = raw_from_gt
        self.min_area_px = int(min_area_px)
        self._index("rgb-imgs", "rgb-imgs/*-rgb.jpg", "-rgb.jpg", SYN_LAYOUT, "ClearGrasp synthetic")

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "ClearGraspSyntheticDataset")
        sid, folder, key = self._items[i]
        rgb = read_rgb(folder / "rgb-imgs" / f"{key}-rgb.jpg")
        shape = rgb.shape[:2]
        depth_path = require_file(
            folder / "depth-imgs-rectified" / f"{key}-depth-rectified.exr", "ClearGrasp depth", SYN_LAYOUT
        )
        seg_path = require_file(
            folder / "segmentation-masks" / f"{key}-segmentation-mask.png", "ClearGrasp mask", SYN_LAYOUT
        )
        json_path = require_file(folder / "json-files" / f"{key}-masks.json", "ClearGrasp json", SYN_LAYOUT)
        gt = read_depth_exr(depth_path)
        seg = _read_mask(seg_path)
        _check_size(depth_path, gt, shape)
        _check_size(seg_path, seg, shape)
        try:
            info = json.loads(json_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{json_path}: not valid JSON ({exc})") from exc
        intr = cleargrasp_synthetic_intrinsics(info, shape[1], shape[0])
        variant_path = folder / "variant-masks" / f"{key}-variantMasks.exr"
        instance_values = info.get("variants", {}).get("masks_and_poses_by_pixel_value", {})
        object_ids = None
        if variant_path.is_file() and instance_values:
            values = cv2().imread(str(variant_path), cv2().IMREAD_UNCHANGED | cv2().IMREAD_ANYDEPTH)
            if values is None:
                raise InputError(f"{variant_path}: cannot decode as EXR (corrupted file?)")
            values = np.rint(values[..., 0] if values.ndim == 3 else values).astype(np.int64)
            _check_size(variant_path, values, shape)
            ids = sorted(int(k) for k in instance_values)
            masks = np.stack([values == v for v in ids]) if ids else np.zeros((0, *shape), bool)
            keep = masks.reshape(len(ids), -1).sum(axis=1) >= self.min_area_px
            masks, object_ids = masks[keep], np.asarray(ids, dtype=np.int64)[keep]
        else:
            masks = masks_from_binary(seg, self.min_area_px)
        raw = np.where(seg, 0.0, gt).astype(np.float32) if self.raw_from_gt else None
        meta = {
            "folder": str(folder),
            "key": key,
            "depth_raw_source": "gt_with_transparent_removed" if self.raw_from_gt else None,
        }
        return _sample(sid, rgb, raw, gt, intr, masks, meta, object_ids)
