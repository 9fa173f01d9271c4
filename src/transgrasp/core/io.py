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
import glob
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.frame import validate_depth_m, validate_rgb
from transgrasp.core.matfile import load_mat

__all__ = [
    "atomic_dir",
    "atomic_path",
    "atomic_save_json",
    "atomic_save_npy",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "cv2",
    "depth_from_uint16",
    "depth_to_uint16",
    "discard_dir",
    "ensure_output_dir",
    "imread_checked",
    "load_mat",
    "load_npy",
    "read_depth",
    "read_depth_exr",
    "read_depth_png",
    "read_graspnet_factor_depth",
    "read_rgb",
    "remove_temporaries",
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
        raise InputError(f"output folder does not exist: {parent}; create it or choose another output path")
    if not os.access(parent, os.W_OK):
        raise InputError(f"output folder is not writable: {parent}; choose another output path or fix its permissions")
    if path.is_dir():
        raise InputError(f"output {path} is a folder; give a file path (e.g. inside that folder)")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates the file 0600; the output gets the mode an ordinary open() would give it
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``path``; it becomes ``path`` (replacing a folder there) on success.

    Fill the folder inside the ``with``; an exception removes it and leaves ``path`` untouched. Readers
    never see a half-written folder: it is staged as ``.<name>.<random>.tmp`` and renamed. Replacing an
    existing folder takes two renames (the old one aside as ``.<name>.<random>.old``, then the new one
    in); a kill between them leaves no ``path`` and the old folder hidden, never a mixture of the two.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder does not exist: {parent}; create it or choose another output path")
    if path.exists() and not path.is_dir():
        raise InputError(f"output {path} is a file; give a folder path")
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700 folders
        if path.exists():
            trash = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=parent))
            os.replace(path, trash / "old")
            os.replace(tmp, path)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def discard_dir(path: str | Path) -> None:
    """Delete the folder ``path`` so that a kill midway leaves no half-deleted ``path``.

    The folder is renamed to a hidden ``.<name>.<random>.old`` first (one atomic step), then removed;
    :func:`remove_temporaries` clears what a killed removal left.
    """
    path = Path(path)
    trash = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
    os.replace(path, trash / "old")
    shutil.rmtree(trash, ignore_errors=True)


def remove_temporaries(folder: str | Path, prefix: str) -> list[Path]:
    """Remove what killed atomic writes left in ``folder``: its hidden entries ``.<prefix>*`` (files or folders).

    :func:`atomic_path`, :func:`atomic_dir` and :func:`discard_dir` stage ``folder/name`` as
    ``folder/.name.<random>...``, so ``prefix="name."`` matches the leftovers of one output and
    ``prefix="step_"`` those of every ``step_*`` output. Call it where no other process writes these
    outputs at the same time (a rerun's start), or it removes that process's staging files.

    Returns:
        The removed paths, sorted.
    """
    folder = Path(folder)
    if not prefix:
        raise InputError("remove_temporaries needs a non-empty prefix (it would match every hidden entry)")
    if not folder.is_dir():
        return []
    removed = sorted(folder.glob(f".{glob.escape(prefix)}*"))
    for p in removed:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
    return removed


def check_output_path(path: str | Path, *, folder: bool = False, flag: str = "--out") -> Path:
    """Fail before any work when ``path`` cannot be written; creates nothing.

    ``folder=False``: ``path`` is a file whose folder must exist (writers do not create it);
    ``folder=True``: ``path`` is a folder, created later (with its parents) by :func:`ensure_output_dir`.
    Writability is tested by opening a temporary file in the nearest existing folder, so a
    read-only file system or a pseudo file system (``/proc``) is caught even when running as root.

    Raises:
        InputError: naming ``flag`` and the fix.
    """
    path = Path(path)
    if folder and path.exists() and not path.is_dir():
        raise InputError(f"{flag} {path} exists and is not a folder; choose a folder path")
    if not folder and path.is_dir():
        raise InputError(f"{flag} {path} is a folder; give a file path, e.g. {path / 'result.json'}")
    if folder:
        anchor = path
        while not anchor.exists() and anchor != anchor.parent:
            anchor = anchor.parent
    else:
        anchor = path.parent if str(path.parent) else Path(".")
        if not anchor.exists():
            raise InputError(f"{flag} {path}: folder {anchor} does not exist; create it or choose another path")
    if not anchor.is_dir():
        raise InputError(f"{flag} {path}: {anchor} is a file, not a folder; choose another path")
    try:
        with tempfile.TemporaryFile(dir=anchor):
            pass
    except OSError as exc:
        raise InputError(
            f"{flag} {path}: cannot write in {anchor} ({exc.strerror}); choose a writable location"
        ) from exc
    return path


def ensure_output_dir(path: str | Path, flag: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents) after :func:`check_output_path` accepts it."""
    path = check_output_path(path, folder=True, flag=flag)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create {flag} folder {path}: {exc.strerror}; choose a writable location") from exc
    return path


def load_npy(path: str | Path, what: str = "array") -> np.ndarray:
    """A plain numeric ``.npy`` array (no pickles); a missing, truncated or foreign file raises :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} file not found: {path}")
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:  # a corrupt header reaches numpy's parser: ValueError, SyntaxError, TokenError, ...
        raise InputError(
            f"{path}: not a readable .npy array ({type(exc).__name__}: {exc}); a plain numeric array is expected: "
            "write it with numpy.save"
        ) from exc
    if not isinstance(arr, np.ndarray):  # an .npz archive under a .npy name
        raise InputError(f"{path}: an .npz archive, not an .npy array; save one array with numpy.save")
    if arr.dtype.kind not in "iuf":
        raise InputError(f"{path}: {what} must be numeric, got dtype {arr.dtype}")
    return arr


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
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _check_png_chunks(path: Path, what: str) -> None:
    """A PNG whose chunk lengths run past the end of the file is corrupt: say so before OpenCV tries.

    (OpenCV allocates what a corrupt length claims — gigabytes, for seconds — before it fails.)
    """
    with path.open("rb") as fh:
        if fh.read(8) != _PNG_SIGNATURE:
            return
        size = path.stat().st_size
        pos = 8
        while pos + 12 <= size:
            fh.seek(pos)
            length = int.from_bytes(fh.read(4), "big")
            if pos + 12 + length > size:
                raise InputError(f"{path}: cannot decode as {what} (truncated or corrupt PNG)")
            pos += 12 + length


def read_rgb(path: str | Path) -> np.ndarray:
    """Read PNG/JPG as (H, W, 3) uint8 RGB (alpha dropped, grey stacked, 16-bit scaled)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"image file not found: {path}")
    img = imread_checked(path, cv2().IMREAD_UNCHANGED, "a colour image (is it a PNG/JPG?)")
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"{path}: a colour image must be 8- or 16-bit, got {img.dtype}; save it as an 8-bit PNG/JPG")
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"{path}: a colour image must have 1, 3 or 4 channels, got shape {img.shape}")
    return np.ascontiguousarray(img[..., ::-1])


def imread_checked(path: Path, flags: int, what: str) -> np.ndarray:
    """OpenCV's imread with every failure (undecodable, truncated, too large) as an :class:`InputError`."""
    _check_png_chunks(path, what)
    try:
        img = cv2().imread(str(path), flags)
    except cv2().error as exc:
        raise InputError(f"{path}: cannot decode as {what} ({str(exc).strip().splitlines()[-1]})") from exc
    if img is None or img.size == 0:
        raise InputError(f"{path}: cannot decode as {what}")
    return img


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
    _check_depth_scale(depth_scale)
    units = np.round(depth.astype(np.float64) * depth_scale)
    if units.max(initial=0) > 65535:
        raise InputError(
            f"depth up to {depth.max():.3f} m does not fit uint16 at depth_scale={depth_scale}; "
            f"use depth_scale <= {65535 / depth.max():.0f}"
        )
    return units.astype(np.uint16)


def _check_depth_scale(depth_scale: float) -> None:
    if not np.isfinite(depth_scale) or depth_scale <= 0:
        raise InputError(
            f"depth_scale must be a positive number of depth units per metre (1000 = millimetres), got {depth_scale}"
        )


def depth_from_uint16(raw: np.ndarray, depth_scale: float = 1000.0) -> np.ndarray:
    """uint16 units -> float32 metres (``raw / depth_scale``), 0 stays missing."""
    raw = np.asarray(raw)
    if raw.dtype not in (np.uint16, np.uint8, np.int16, np.int32, np.uint32, np.int64):
        raise InputError(f"raw depth must be an integer image, got {raw.dtype}")
    _check_depth_scale(depth_scale)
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
    raw = imread_checked(path, cv2().IMREAD_UNCHANGED, "a 16-bit depth image")
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise InputError(f"{path}: a depth PNG must be single-channel 16-bit, got {raw.dtype} with shape {raw.shape}")
    return depth_from_uint16(raw, depth_scale)


def write_depth_exr(path: str | Path, depth_m: np.ndarray) -> None:
    depth, _ = validate_depth_m(depth_m)
    with atomic_path(path, suffix=".exr") as tmp:
        if not cv2().imwrite(str(tmp), depth.astype(np.float32)):
            raise InputError(f"OpenCV could not write EXR {path}")


def read_depth_exr(path: str | Path, nonfinite: str = "zero", units_per_m: float = 1.0) -> np.ndarray:
    """Read a float EXR depth (the first channel of a multi-channel file) as float32 metres.

    ClearGrasp EXRs hold metres and mark missing depth with 0 or NaN; NaN/inf become 0 by
    default. ``units_per_m`` is what the file stores per metre (1000 for millimetres): the
    values are converted *before* they are checked, so a millimetre EXR read with 1000 passes.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"depth file not found: {path}")
    img = imread_checked(path, cv2().IMREAD_UNCHANGED | cv2().IMREAD_ANYDEPTH, "an EXR depth image")
    if img.ndim == 3:
        img = img[..., 0]
    if img.ndim != 2:
        raise InputError(f"{path}: an EXR depth must be one image plane, got shape {img.shape}")
    _check_depth_scale(units_per_m)
    metres = (img.astype(np.float64) / units_per_m).astype(np.float32) if units_per_m != 1.0 else img.astype(np.float32)
    depth, _ = validate_depth_m(metres, name=str(path), nonfinite=nonfinite)  # type: ignore[arg-type]
    return depth


def read_graspnet_factor_depth(meta_path: str | Path) -> float:
    """``factor_depth`` (depth units per metre) from a GraspNet-1Billion ``meta.mat``."""
    meta_path = Path(meta_path)
    if not meta_path.is_file():
        raise InputError(f"meta file not found: {meta_path}")
    meta = load_mat(meta_path)
    if "factor_depth" not in meta:
        raise InputError(f"{meta_path}: no 'factor_depth' entry; give --depth-scale (depth units per metre) instead")
    try:
        factor = np.asarray(meta["factor_depth"], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{meta_path}: 'factor_depth' is not a number ({exc}); give --depth-scale instead") from exc
    if factor.size != 1 or not np.isfinite(factor[0]) or factor[0] <= 0:
        raise InputError(
            f"{meta_path}: 'factor_depth' must be one positive number (depth units per metre), got "
            f"{factor.tolist()[:4]}; give --depth-scale instead"
        )
    return float(factor[0])


def read_depth(
    path: str | Path,
    depth_scale: float | None = None,
    depth_unit: str | None = None,
    nonfinite: str = "raise",
    *,
    integer_scale: float | None = None,
) -> np.ndarray:
    """Read depth from PNG (16-bit), EXR or NPY as float32 metres, checked (:func:`validate_depth_m`).

    For integer images give ``depth_scale`` (units per metre) or ``depth_unit``
    (``"mm"`` = 1000, ``"cm"`` = 100, ``"m"`` = 1); without either, ``integer_scale`` (e.g. a
    GraspNet ``factor_depth``) or millimetres, as RealSense, TransCG and GraspNet store it. Float
    files (EXR, float NPY) hold metres unless ``depth_unit`` says otherwise; ``depth_scale`` is
    for integer images and is refused for them. Units are applied before the values are checked.
    """
    path = Path(path)
    if depth_scale is not None and depth_unit is not None:
        raise InputError("give either depth_scale or depth_unit, not both")
    units = {"mm": 1000.0, "m": 1.0, "cm": 100.0}
    if depth_unit is not None and depth_unit not in units:
        raise InputError(f"depth_unit must be one of {sorted(units)}, got {depth_unit!r}")
    if nonfinite not in ("raise", "zero"):
        raise InputError(f"nonfinite policy must be 'raise' or 'zero', got {nonfinite!r}")
    if depth_scale is not None:
        _check_depth_scale(depth_scale)
    suffix = path.suffix.lower()
    if suffix not in (".exr", ".npy", ".png", ".tif", ".tiff"):
        raise InputError(f"{path}: unknown depth format {suffix!r}; use a 16-bit .png, .exr or .npy")
    if not path.is_file():
        raise InputError(f"depth file not found: {path}")
    float_units = units[depth_unit] if depth_unit else 1.0
    integer_units = (
        depth_scale if depth_scale is not None else units[depth_unit] if depth_unit else integer_scale or 1000.0
    )
    if suffix == ".exr":
        if depth_scale is not None:
            raise InputError(
                f"{path} holds float depth: --depth-scale is for integer images; give --depth-unit mm|cm|m"
            )
        return read_depth_exr(path, nonfinite=nonfinite, units_per_m=float_units)
    if suffix == ".npy":
        arr = load_npy(path, "depth")
        if np.issubdtype(arr.dtype, np.integer):
            metres = depth_from_uint16(arr, integer_units)
        else:
            if depth_scale is not None:
                raise InputError(
                    f"{path} holds float depth ({arr.dtype}): --depth-scale is for integer images; "
                    "give --depth-unit mm|cm|m"
                )
            metres = arr.astype(np.float64) / float_units
    else:
        metres = read_depth_png(path, integer_units)
    depth, _ = validate_depth_m(metres, name=str(path), nonfinite=nonfinite)  # type: ignore[arg-type]
    return depth
