"""Pinhole camera intrinsics.

Convention
----------
OpenCV camera frame: x right, y down, z forward (metres). Pixel ``(u, v)`` has
its centre at integer coordinates, so the image spans ``[-0.5, width - 0.5]``.
A point ``(x, y, z)`` projects to ``u = fx * x / z + cx``, ``v = fy * y / z + cy``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError

__all__ = ["MAX_IMAGE_SIDE_PX", "CameraIntrinsics", "D435_COLOR_640x480"]

#: No camera image is wider or taller than this (16-bit PNG's limit); a larger size is a wrong number.
MAX_IMAGE_SIDE_PX = 65535


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an undistorted image.

    Attributes:
        fx, fy: focal lengths in pixels.
        cx, cy: principal point in pixels (pixel centres at integers).
        width, height: image size in pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            try:
                value = float(getattr(self, name))
            except (TypeError, ValueError) as exc:
                raise InputError(
                    f"CameraIntrinsics.{name} must be a number of pixels, got {getattr(self, name)!r}"
                ) from exc
            if not np.isfinite(value):
                raise InputError(f"CameraIntrinsics.{name} is {value}; intrinsics must be finite numbers")
            object.__setattr__(self, name, value)
        if self.fx <= 0 or self.fy <= 0:
            raise InputError(f"CameraIntrinsics focal lengths must be positive pixels, got fx={self.fx}, fy={self.fy}")
        for name in ("width", "height"):
            value = getattr(self, name)
            try:
                ok = not isinstance(value, bool) and int(value) == value and 0 < int(value) <= MAX_IMAGE_SIDE_PX
            except (TypeError, ValueError, OverflowError):
                ok = False
            if not ok:
                raise InputError(
                    f"CameraIntrinsics.{name} must be a positive integer of pixels (at most {MAX_IMAGE_SIDE_PX}), "
                    f"got {value!r}"
                )
            object.__setattr__(self, name, int(value))

    # ------------------------------------------------------------------ views
    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix, float64."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)`` as numpy arrays are shaped."""
        return (self.height, self.width)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    # ------------------------------------------------------------ conversions
    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics of the same camera resampled to ``width x height``.

        With pixel centres at integers, a resize by ``s`` maps ``u -> (u + 0.5) s - 0.5``,
        so the principal point moves by that rule, not by a plain ``c * s``.
        """
        if int(width) <= 0 or int(height) <= 0:
            raise InputError(f"cannot scale intrinsics to {width}x{height}; give a positive size")
        sx = width / self.width
        sy = height / self.height
        return CameraIntrinsics(
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            width=int(width),
            height=int(height),
        )

    def cropped(self, x0: int, y0: int, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics of the window ``image[y0 : y0 + height, x0 : x0 + width]`` of this image.

        A crop moves the pixel grid, not the camera: the focal lengths stay and the principal
        point shifts by the window's origin (``cx - x0``, ``cy - y0``), so a pixel's ray is the
        same in both images.

        >>> CameraIntrinsics(100.0, 100.0, 32.0, 24.0, 64, 48).cropped(10, 4, 20, 16).K[:2, 2].tolist()
        [22.0, 20.0]
        """
        x0, y0, width, height = int(x0), int(y0), int(width), int(height)
        if width <= 0 or height <= 0:
            raise InputError(f"cannot crop intrinsics to {width}x{height}; give a positive size")
        if x0 < 0 or y0 < 0 or x0 + width > self.width or y0 + height > self.height:
            raise InputError(
                f"crop {width}x{height} at ({x0}, {y0}) leaves the {self.width}x{self.height} image; "
                "clip the window to the image first"
            )
        return CameraIntrinsics(
            fx=self.fx, fy=self.fy, cx=self.cx - x0, cy=self.cy - y0, width=width, height=height
        )

    @classmethod
    def from_K(cls, K: np.ndarray, width: int, height: int) -> CameraIntrinsics:
        """From a 3x3 camera matrix (skew must be 0)."""
        try:
            K = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"camera matrix K must be a 3x3 array of numbers, got {str(K)[:80]!r}") from exc
        if K.shape != (3, 3):
            raise InputError(f"camera matrix K must be 3x3, got shape {K.shape}")
        if abs(K[0, 1]) > 1e-9 or abs(K[2, 2] - 1.0) > 1e-9 or np.any(np.abs(K[2, :2]) > 1e-9):
            raise InputError(f"camera matrix must be [[fx,0,cx],[0,fy,cy],[0,0,1]] (no skew), got {K.tolist()}")
        return cls(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2], width=width, height=height)

    # ------------------------------------------------------------- file forms
    @classmethod
    def from_cleargrasp_yaml(
        cls, path: str | Path, width: int | None = None, height: int | None = None
    ) -> CameraIntrinsics:
        """ClearGrasp ``camera_intrinsics.yaml`` (keys ``fx fy cx cy``, optional size keys).

        The ClearGrasp files give the intrinsics of the image they sit beside; when
        the file has no size, pass the size of that image.
        """
        import yaml

        path = _existing(path)
        try:
            data = yaml.safe_load(path.read_text())
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not a readable YAML file ({' '.join(str(exc).split())})") from exc
        if not isinstance(data, dict):
            raise InputError(f"{path}: expected a YAML mapping with fx, fy, cx, cy")
        return cls._from_mapping(data, path, width, height)

    @classmethod
    def from_json(cls, path: str | Path, width: int | None = None, height: int | None = None) -> CameraIntrinsics:
        """A JSON mapping with ``fx fy cx cy`` (+ size) or ``K`` / ``intrinsic_matrix``."""
        path = _existing(path)
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from exc
        if isinstance(data, dict) and "intrinsics" in data and isinstance(data["intrinsics"], dict):
            data = data["intrinsics"]  # our dataset meta.json
        if not isinstance(data, dict):
            raise InputError(f"{path}: expected a JSON object with fx, fy, cx, cy")
        return cls._from_mapping(data, path, width, height)

    @classmethod
    def from_transcg_npy(cls, path: str | Path, width: int = 1280, height: int = 720) -> CameraIntrinsics:
        """TransCG ``camIntrinsics-D435.npy`` / ``-L515.npy``: a 3x3 K at 1280x720."""
        from transgrasp.core.io import load_npy  # core.io imports this module

        path = _existing(path)
        return cls.from_K(load_npy(path, "intrinsics"), width, height)

    @classmethod
    def from_graspnet_meta(cls, path: str | Path, width: int = 1280, height: int = 720) -> CameraIntrinsics:
        """GraspNet-1Billion ``meta/*.mat`` (``intrinsic_matrix``; images are 1280x720)."""
        from transgrasp.core.matfile import load_mat

        meta = load_mat(_existing(path))
        if "intrinsic_matrix" not in meta:
            raise InputError(
                f"{path}: no 'intrinsic_matrix' entry (keys: {sorted(k for k in meta if not k.startswith('__'))})"
            )
        return cls.from_K(meta["intrinsic_matrix"], width, height)

    @classmethod
    def from_file(cls, path: str | Path, width: int | None = None, height: int | None = None) -> CameraIntrinsics:
        """Read intrinsics from yaml / json / npy / mat, picking the reader by suffix.

        ``width``/``height`` fill in a size the file lacks (npy and mat default to the
        1280x720 of TransCG and GraspNet captures) and are checked against one it has.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix in (".yaml", ".yml"):
            intr = cls.from_cleargrasp_yaml(path, width, height)
        elif suffix == ".json":
            intr = cls.from_json(path, width, height)
        elif suffix == ".npy":
            intr = cls.from_transcg_npy(path, width or 1280, height or 720)
        elif suffix == ".mat":
            intr = cls.from_graspnet_meta(path, width or 1280, height or 720)
        else:
            raise InputError(f"{path}: unknown intrinsics format {suffix!r}; use .yaml, .json, .npy or .mat")
        return intr

    @classmethod
    def _from_mapping(cls, data: dict[str, Any], path: Path, width: int | None, height: int | None) -> CameraIntrinsics:
        K = data.get("K", data.get("intrinsic_matrix", data.get("camera_matrix")))
        if isinstance(K, dict) and "data" in K:  # ROS camera_info yaml
            K = K["data"]
        w = _first(data, ("width", "image_width", "xres", "img_width", "w"))
        h = _first(data, ("height", "image_height", "yres", "img_height", "h"))
        # The file's own size is the size its numbers belong to; a different size the
        # caller asks for is reached by rescaling below.
        file_w = w if w is not None else width
        file_h = h if h is not None else height
        if file_w is None or file_h is None:
            raise InputError(f"{path}: the file gives no image size; pass width and height of the image it belongs to")
        if K is not None:
            try:
                K = np.asarray(K, dtype=float).reshape(3, 3)
            except (TypeError, ValueError) as exc:
                raise InputError(f"{path}: K must hold 9 numbers (a 3x3 camera matrix), got {str(K)[:80]!r}") from exc
            intr = cls.from_K(K, file_w, file_h)
        else:
            missing = [k for k in ("fx", "fy", "cx", "cy") if k not in data]
            if missing:
                raise InputError(f"{path}: missing intrinsics keys {missing}; expected fx, fy, cx, cy")
            intr = cls(fx=data["fx"], fy=data["fy"], cx=data["cx"], cy=data["cy"], width=file_w, height=file_h)
        if width is not None and height is not None and (intr.width, intr.height) != (width, height):
            intr = intr.scaled(width, height)
        return intr


def _first(data: dict[str, Any], keys: tuple[str, ...]) -> Any:
    for key in keys:
        if key in data and data[key] is not None:
            return data[key]
    return None


def _existing(path: str | Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"intrinsics file not found: {path}")
    return path


#: Intel RealSense D435(i) colour stream at 640x480 (typical factory calibration).
D435_COLOR_640x480 = CameraIntrinsics(fx=615.0, fy=615.0, cx=319.5, cy=239.5, width=640, height=480)
