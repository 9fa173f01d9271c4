"""The support plane the objects stand on (the table, the bench), in one camera or world frame.

One type for every room that needs it: the grasp stage's collision and tilt checks, the object models'
footing, the readers' true bench planes and the pipeline's fitted table.

Convention
----------
``height(p) = normal · p + offset_m`` (metres) is > 0 above the plane; ``normal`` is the unit "up"
direction in ``frame``, pointing from the table toward the camera side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = ["TablePlane"]


@dataclass(frozen=True)
class TablePlane:
    """The support plane: ``height(p) = normal · p + offset_m`` (metres), > 0 above the table.

    ``normal`` is the unit "up" direction in ``frame`` (pointing from the table toward the
    camera side).
    """

    normal: np.ndarray
    offset_m: float
    frame: str = "cam"

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=np.float64).reshape(-1)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise InputError(f"table normal must be a finite non-zero 3-vector, got {self.normal!r}")
        if not np.isfinite(self.offset_m):
            raise InputError("table offset_m must be finite")
        scale = float(np.linalg.norm(n))
        object.__setattr__(self, "normal", n / scale)
        object.__setattr__(self, "offset_m", float(self.offset_m) / scale)

    @classmethod
    def from_base_height(cls, height_m: float, T_base_cam: RigidTransform) -> TablePlane:
        """Table at ``z_base = height_m`` (base z up), expressed in ``T_base_cam.from_frame``."""
        R = T_base_cam.rotation
        return cls(R[2, :].copy(), float(T_base_cam.translation[2] - height_m), T_base_cam.from_frame)

    @classmethod
    def fit(cls, points: np.ndarray, viewpoint: np.ndarray | None = None, frame: str = "cam") -> TablePlane:
        """Least-squares plane through (N, 3) table points; normal oriented toward ``viewpoint`` (default origin)."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.all(np.isfinite(pts)):
            raise InputError(f"table points must be a finite (N>=3, 3) array, got shape {pts.shape}")
        mean = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
        n = vt[2]
        view = np.zeros(3) if viewpoint is None else np.asarray(viewpoint, dtype=np.float64)
        if n @ (view - mean) < 0:
            n = -n
        return cls(n, float(-n @ mean), frame)

    def height_of(self, points: np.ndarray) -> np.ndarray:
        """Signed height (metres) of (..., 3) points above the plane."""
        return np.asarray(points) @ self.normal + self.offset_m

    def to_dict(self) -> dict[str, Any]:
        """``{"frame", "normal", "offset_m"}`` as plain JSON data."""
        return {"frame": self.frame, "normal": self.normal.tolist(), "offset_m": self.offset_m}

    def transformed(self, T: RigidTransform) -> TablePlane:
        """The same plane in ``T.to_frame``."""
        if T.from_frame != self.frame:
            raise InputError(f"{T.name} maps from {T.from_frame!r}, but the table plane is in {self.frame!r}")
        n = T.rotation @ self.normal
        point = T.apply((-self.offset_m * self.normal)[None])[0]
        return TablePlane(n, float(-n @ point), T.to_frame)
