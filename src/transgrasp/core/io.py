"""Image, depth and array IO with atomic writes.

Every writer goes through :func:`atomic_path`: the data lands in a temporary file
in the target's folder and is renamed over the target only when complete, so a
crash or a full disk never leaves a half-written output.

Depth conventions at the boundary
---------------------------------
- 16-bit PNG: ``uint16 = round(depth_m * depth_scale)``; ``depth_scale`` units per
  metre (1000 = millimetres, the RealSense/TransCG default; GraspNet-1Billion's
  ``factor_depth`` is the same number). 0 stays 0 = missing.
- EXR: float32 metres (ClearGrasp), read through OpenCV with
  ``OPENCV_IO_ENABLE_OPENEXR=1`` set before OpenCV is imported.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.frame import validate_depth_m, validate_rgb

__all__ = [
    "atomic_path",
    "atomic_save_json",
    "atomic_save_npy",
    "atomic_write_bytes",
    "atomic_write_text",
    "cv2",
    "depth_from_uint16",
    "depth_to_uint16",
    "read_depth",
    "read_depth_exr",
    "read_depth_png",
    "read_graspnet_factor_depth",
    "read_rgb",
    "write_depth_exr",
    "write_depth_png",
    "write_rgb",
]


def _import_cv2() -> Any:
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    import cv2 as _cv2

    return _cv2


def cv2() -> Any:
    """OpenCV, imported with EXR support enabled."""
    return _import_cv2()


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder does not exist: {parent}")
    if not os.access(parent, os.W_OK):
        raise InputError(f"output folder is not writable: {parent}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")


def atomic_save_json(path: str | Path, obj: Any, indent: int = 2) -> None:
    """Write JSON (numpy arrays and scalars allowed) atomically, keys in insertion order."""
    atomic_write_text(path, json.dumps(obj, indent=indent, default=_json_default, allow_nan=False) + "\n")


def atomic_save_npy(path: str | Path, array: np.ndarray) -> None:
    with atomic_path(path, suffix=".npy") as tmp:
        np.save(tmp, np.asarray(array), allow_pickle=False)


# ------------------------------------------------------------------- images
def read_rgb(path: str | Path) -> np.ndarray:
    """Read PNG/JPG as (H, W, 3) uint8 RGB (alpha dropped, grey stacked, 16-bit scaled)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"image file not found: {path}")
    img = cv2().imread(str(path), cv2().IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{path}: cannot decode as an image (is it a PNG/JPG?)")
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    elif img.shape[2] == 4:
        img = img[..., :3]
    return np.ascontiguousarray(img[..., ::-1])


def write_rgb(path: str | Path, rgb: np.ndarray, jpeg_quality: int = 95) -> None:
    """Write an (H, W, 3) uint8 RGB image (format from the suffix)."""
    rgb = validate_rgb(rgb)
    path = Path(path)
    params: list[int] = []
    if path.suffix.lower() in (".jpg", ".jpeg"):
        params = [cv2().IMWRITE_JPEG_QUALITY, int(jpeg_quality)]
    with atomic_path(path) as tmp:
        if not cv2().imwrite(str(tmp), np.ascontiguousarray(rgb[..., ::-1]), params):
            raise InputError(f"OpenCV could not write {path}")


# -------------------------------------------------------------------- depth
def depth_to_uint16(depth_m: np.ndarray, depth_scale: float = 1000.0) -> np.ndarray:
    """Metres -> uint16 units (``round(d * depth_scale)``), 0 stays missing.

    Raises:
        InputError: when a depth does not fit in 16 bits at this scale.
    """
    depth, _ = validate_depth_m(depth_m)
    if depth_scale <= 0:
        raise InputError(f"depth_scale must be positive (units per metre), got {depth_scale}")
    units = np.round(depth.astype(np.float64) * depth_scale)
    if units.max(initial=0) > 65535:
        raise InputError(
            f"depth up to {depth.max():.3f} m does not fit uint16 at depth_scale={depth_scale}; "
            f"use depth_scale <= {65535 / depth.max():.0f}"
        )
    return units.astype(np.uint16)


def depth_from_uint16(raw: np.ndarray, depth_scale: float = 1000.0) -> np.ndarray:
    """uint16 units -> float32 metres (``raw / depth_scale``), 0 stays missing."""
    raw = np.asarray(raw)
    if raw.dtype not in (np.uint16, np.uint8, np.int32, np.uint32, np.int64):
        raise InputError(f"raw depth must be an integer image, got {raw.dtype}")
    if depth_scale <= 0:
        raise InputError(f"depth_scale must be positive (units per metre), got {depth_scale}")
    return (raw.astype(np.float64) / depth_scale).astype(np.float32)


def write_depth_png(path: str | Path, depth_m: np.ndarray, depth_scale: float = 1000.0) -> None:
    """Write metres as a 16-bit PNG of ``round(depth_m * depth_scale)``."""
    units = depth_to_uint16(depth_m, depth_scale)
    with atomic_path(path, suffix=".png") as tmp:
        if not cv2().imwrite(str(tmp), units):
            raise InputError(f"OpenCV could not write {path}")


def read_depth_png(path: str | Path, depth_scale: float = 1000.0) -> np.ndarray:
    """Read a 16-bit depth PNG as float32 metres."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"depth file not found: {path}")
    raw = cv2().imread(str(path), cv2().IMREAD_UNCHANGED)
    if raw is None:
        raise InputError(f"{path}: cannot decode as an image")
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise InputError(f"{path}: a depth PNG must be single-channel 16-bit, got {raw.dtype} with shape {raw.shape}")
    return depth_from_uint16(raw, depth_scale)


def write_depth_exr(path: str | Path, depth_m: np.ndarray) -> None:
    depth, _ = validate_depth_m(depth_m)
    with atomic_path(path, suffix=".exr") as tmp:
        if not cv2().imwrite(str(tmp), depth.astype(np.float32)):
            raise InputError(f"OpenCV could not write EXR {path}")


def read_depth_exr(path: str | Path, nonfinite: str = "zero") -> np.ndarray:
    """Read a float EXR depth (metres; the first channel of a multi-channel file).

    ClearGrasp EXRs mark missing depth with 0 or NaN; NaN/inf become 0 by default.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"depth file not found: {path}")
    img = cv2().imread(str(path), cv2().IMREAD_UNCHANGED | cv2().IMREAD_ANYDEPTH)
    if img is None:
        raise InputError(f"{path}: cannot decode as EXR")
    if img.ndim == 3:
        img = img[..., 0]
    depth, _ = validate_depth_m(img.astype(np.float32), name=str(path), nonfinite=nonfinite)  # type: ignore[arg-type]
    return depth


def read_graspnet_factor_depth(meta_path: str | Path) -> float:
    """``factor_depth`` (depth units per metre) from a GraspNet-1Billion ``meta.mat``."""
    from scipy.io import loadmat

    meta_path = Path(meta_path)
    if not meta_path.is_file():
        raise InputError(f"meta file not found: {meta_path}")
    meta = loadmat(str(meta_path))
    if "factor_depth" not in meta:
        raise InputError(f"{meta_path}: no 'factor_depth' entry")
    return float(np.asarray(meta["factor_depth"]).reshape(-1)[0])


def read_depth(
    path: str | Path,
    depth_scale: float | None = None,
    depth_unit: str | None = None,
    nonfinite: str = "raise",
) -> np.ndarray:
    """Read depth from PNG (16-bit), EXR or NPY as float32 metres.

    For integer images give ``depth_scale`` (units per metre) or ``depth_unit``
    (``"mm"`` = 1000, ``"m"`` = 1); the default is millimetres, as RealSense,
    TransCG and GraspNet store it. For float files ``depth_unit="mm"`` divides by 1000.
    """
    path = Path(path)
    if depth_scale is not None and depth_unit is not None:
        raise InputError("give either depth_scale or depth_unit, not both")
    units = {"mm": 1000.0, "m": 1.0, "cm": 100.0}
    if depth_unit is not None and depth_unit not in units:
        raise InputError(f"depth_unit must be one of {sorted(units)}, got {depth_unit!r}")
    suffix = path.suffix.lower()
    if suffix == ".exr":
        depth = read_depth_exr(path, nonfinite="zero" if nonfinite == "zero" else "raise")
        if depth_unit is not None:
            depth = (depth / units[depth_unit]).astype(np.float32)
        return depth
    if suffix == ".npy":
        if not path.is_file():
            raise InputError(f"depth file not found: {path}")
        arr = np.load(path, allow_pickle=False)
        if np.issubdtype(arr.dtype, np.integer):
            return depth_from_uint16(arr, depth_scale or units.get(depth_unit or "mm", 1000.0))
        depth, _ = validate_depth_m(
            arr / (units[depth_unit] if depth_unit else 1.0),
            name=str(path),
            nonfinite=nonfinite,  # type: ignore[arg-type]
        )
        return depth
    if suffix in (".png", ".tif", ".tiff"):
        scale = depth_scale if depth_scale is not None else units[depth_unit or "mm"]
        return read_depth_png(path, scale)
    raise InputError(f"{path}: unknown depth format {suffix!r}; use a 16-bit .png, .exr or .npy")
