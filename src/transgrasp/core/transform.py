"""Rigid transforms that carry their frames.

Convention
----------
``T_a_b`` maps points expressed in frame ``b`` into frame ``a``:
``p_a = T_a_b @ p_b``. So ``T_a_b.to_frame == "a"`` and ``T_a_b.from_frame == "b"``,
and ``T_a_c = T_a_b @ T_b_c`` is only defined when the inner frames agree.
Quaternions are ``(w, x, y, z)``, scalar first, unit norm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transgrasp.core.errors import FrameMismatchError, InputError

__all__ = [
    "RigidTransform",
    "axis_angle_to_matrix",
    "check_rotation",
    "matrix_to_axis_angle",
    "matrix_to_quat",
    "quat_to_matrix",
]

_ORTHO_TOL = 1e-5


def check_rotation(R: np.ndarray, name: str = "rotation", tol: float = _ORTHO_TOL) -> np.ndarray:
    """Return ``R`` as float64 (3, 3) after checking it is a proper rotation.

    Raises:
        InputError: wrong shape, non-finite entries, ``R^T R != I`` beyond ``tol``, or det -1.
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3):
        raise InputError(f"{name} must be a 3x3 matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError(f"{name} contains NaN or inf")
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > tol:
        raise InputError(
            f"{name} is not orthonormal (max |R^T R - I| = {err:.2e} > {tol:.0e}); "
            "re-orthonormalise it (e.g. with an SVD) before use"
        )
    if np.linalg.det(R) < 0:
        raise InputError(f"{name} has determinant -1 (a reflection, not a rotation); flip one axis")
    return R


def quat_to_matrix(q: Sequence[float] | np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` -> 3x3 rotation matrix."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (4,):
        raise InputError(f"quaternion must have 4 entries (w, x, y, z), got shape {q.shape}")
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise InputError(f"quaternion {q.tolist()} has zero or non-finite norm")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """3x3 rotation -> unit quaternion ``(w, x, y, z)`` with ``w >= 0`` (Shepperd's method)."""
    R = check_rotation(R)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def axis_angle_to_matrix(axis: Sequence[float] | np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues' formula: rotation of ``angle_rad`` about the unit ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    if axis.shape != (3,):
        raise InputError(f"rotation axis must have 3 entries, got shape {axis.shape}")
    n = np.linalg.norm(axis)
    if n < 1e-12:
        raise InputError("rotation axis has zero length")
    k = axis / n
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * Kx + (1 - np.cos(angle_rad)) * (Kx @ Kx)


def matrix_to_axis_angle(R: np.ndarray) -> tuple[np.ndarray, float]:
    """3x3 rotation -> ``(unit axis, angle in [0, pi])``; axis is +z for the identity."""
    q = matrix_to_quat(R)
    s = np.linalg.norm(q[1:])
    if s < 1e-12:
        return np.array([0.0, 0.0, 1.0]), 0.0
    angle = 2.0 * np.arctan2(s, q[0])
    return q[1:] / s, float(angle)


@dataclass(frozen=True)
class RigidTransform:
    """A proper rigid transform ``T_to_from`` with named frames.

    Attributes:
        rotation: (3, 3) float64 proper rotation.
        translation: (3,) float64, metres.
        from_frame: the frame points are expressed in before the transform.
        to_frame: the frame they are expressed in after it.
    """

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    from_frame: str = "unassigned"
    to_frame: str = "world"

    def __post_init__(self) -> None:
        R = check_rotation(self.rotation, f"rotation of T_{self.to_frame}_{self.from_frame}")
        t = np.asarray(self.translation, dtype=np.float64).reshape(-1)
        if t.shape != (3,):
            raise InputError(f"translation must have 3 entries (metres), got shape {np.shape(self.translation)}")
        if not np.all(np.isfinite(t)):
            raise InputError("translation contains NaN or inf")
        if (
            not isinstance(self.from_frame, str)
            or not isinstance(self.to_frame, str)
            or not self.from_frame
            or not self.to_frame
        ):
            raise InputError("from_frame and to_frame must be non-empty strings")
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", t)

    # -------------------------------------------------------------- builders
    @classmethod
    def identity(cls, frame: str) -> RigidTransform:
        return cls(np.eye(3), np.zeros(3), from_frame=frame, to_frame=frame)

    @classmethod
    def from_matrix(cls, T: np.ndarray, from_frame: str, to_frame: str) -> RigidTransform:
        """From a 4x4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]``."""
        T = np.asarray(T, dtype=np.float64)
        if T.shape != (4, 4):
            raise InputError(f"homogeneous transform must be 4x4, got shape {T.shape}")
        if np.abs(T[3] - np.array([0, 0, 0, 1])).max() > 1e-9:
            raise InputError(f"last row of a rigid 4x4 transform must be [0, 0, 0, 1], got {T[3].tolist()}")
        return cls(T[:3, :3], T[:3, 3], from_frame=from_frame, to_frame=to_frame)

    @classmethod
    def from_quaternion(
        cls, quat_wxyz: Sequence[float], translation: Sequence[float], from_frame: str, to_frame: str
    ) -> RigidTransform:
        return cls(quat_to_matrix(quat_wxyz), np.asarray(translation, float), from_frame, to_frame)

    @classmethod
    def from_axis_angle(
        cls, axis: Sequence[float], angle_rad: float, translation: Sequence[float], from_frame: str, to_frame: str
    ) -> RigidTransform:
        return cls(axis_angle_to_matrix(axis, angle_rad), np.asarray(translation, float), from_frame, to_frame)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RigidTransform:
        return cls.from_matrix(np.asarray(data["matrix"]), data["from_frame"], data["to_frame"])

    # ----------------------------------------------------------------- views
    @property
    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix (a fresh float64 array)."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.translation
        return T

    @property
    def quaternion(self) -> np.ndarray:
        """``(w, x, y, z)`` with ``w >= 0``."""
        return matrix_to_quat(self.rotation)

    @property
    def axis_angle(self) -> tuple[np.ndarray, float]:
        return matrix_to_axis_angle(self.rotation)

    @property
    def name(self) -> str:
        return f"T_{self.to_frame}_{self.from_frame}"

    def to_dict(self) -> dict[str, Any]:
        return {"from_frame": self.from_frame, "to_frame": self.to_frame, "matrix": self.matrix.tolist()}

    # ------------------------------------------------------------ operations
    def inverse(self) -> RigidTransform:
        """``T_b_a`` from ``T_a_b``."""
        Rt = self.rotation.T
        return RigidTransform(Rt, -Rt @ self.translation, from_frame=self.to_frame, to_frame=self.from_frame)

    def __matmul__(self, other: RigidTransform) -> RigidTransform:
        if not isinstance(other, RigidTransform):
            return NotImplemented
        if self.from_frame != other.to_frame:
            raise FrameMismatchError(
                f"cannot compose {self.name} @ {other.name}: inner frames differ "
                f"({self.from_frame!r} vs {other.to_frame!r}); T_a_b @ T_b_c needs matching b"
            )
        return RigidTransform(
            self.rotation @ other.rotation,
            self.rotation @ other.translation + self.translation,
            from_frame=other.from_frame,
            to_frame=self.to_frame,
        )

    def apply(self, points: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Map ``points`` (..., 3) in ``from_frame`` to ``to_frame``.

        Args:
            points: (..., 3) float array, metres, expressed in ``from_frame``.
            frame: if given, the frame the caller believes the points are in; a
                mismatch with ``from_frame`` raises instead of silently mixing frames.
        """
        if frame is not None and frame != self.from_frame:
            raise FrameMismatchError(f"{self.name} maps points from {self.from_frame!r}, got points in {frame!r}")
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[-1:] != (3,):
            raise InputError(f"points must have shape (..., 3), got {pts.shape}")
        return pts @ self.rotation.T + self.translation

    def apply_vectors(self, vectors: np.ndarray) -> np.ndarray:
        """Rotate direction vectors (..., 3) (normals, axes): no translation."""
        v = np.asarray(vectors, dtype=np.float64)
        if v.shape[-1:] != (3,):
            raise InputError(f"vectors must have shape (..., 3), got {v.shape}")
        return v @ self.rotation.T

    def __repr__(self) -> str:
        t = np.array2string(self.translation, precision=4)
        axis, ang = self.axis_angle
        return f"RigidTransform({self.name}, t={t} m, rot={np.degrees(ang):.2f} deg about {np.round(axis, 3).tolist()})"
