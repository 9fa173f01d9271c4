"""Geometric quality of top-1 grasps against the ideal principal-axis frame (paper Table III).

Convention
----------
For an upright vessel (axis within ``upright_tol_deg`` of up) the ideal is a side grasp:
approach and closing axis orthogonal to the vessel axis ``v`` (height axis ∥ v). For other
objects it is top-down: approach along −up, closing across the axis. All vectors in one frame.

* ``approach_error``: side — the approach's elevation out of the plane ⊥ v, ``|π/2 − ∠(a, v)|``;
  top — ``∠(a, −up)``. This is the paper's angular error θ_err of the approach vector.
* ``frame_error``: geodesic angle from the grasp rotation to the nearest ideal rotation
  (it also counts a tilted closing axis).
* ``height_offset``: ``|(c_g − c_obj) · v|``, the centre offset along the height.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.grasp import rotation_angle_between

__all__ = [
    "approach_error",
    "compare_top1",
    "frame_error",
    "height_offset",
    "ideal_mode",
    "mean_std",
    "paired_p_value",
]


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n < 1e-12:
        raise InputError(f"{name} must be a finite non-zero 3-vector")
    return v / n


def ideal_mode(axis: np.ndarray, up: np.ndarray, upright_tol_deg: float = 30.0) -> str:
    """``"side"`` for an upright object (axis within the tolerance of up), else ``"top"``."""
    c = abs(_unit(axis, "axis") @ _unit(up, "up"))
    return "side" if np.degrees(np.arccos(np.clip(c, 0.0, 1.0))) <= upright_tol_deg else "top"


def approach_error(approaches: np.ndarray, axis: np.ndarray, up: np.ndarray, mode: str | None = None) -> np.ndarray:
    """(N,) radians: approach deviation from the ideal (see module Convention)."""
    a = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    v, u = _unit(axis, "axis"), _unit(up, "up")
    mode = mode or ideal_mode(v, u)
    if mode == "side":
        return np.abs(np.pi / 2 - np.arccos(np.clip(a @ v, -1.0, 1.0)))
    return np.arccos(np.clip(a @ -u, -1.0, 1.0))


def frame_error(rotations: np.ndarray, axis: np.ndarray, up: np.ndarray, mode: str | None = None) -> np.ndarray:
    """(N,) radians: geodesic distance of grasp rotations (N, 3, 3) to the ideal family."""
    R = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    v, u = _unit(axis, "axis"), _unit(up, "up")
    mode = mode or ideal_mode(v, u)
    if mode == "side":
        # ideal family: height axis ∥ ±v, rotation about v free -> distance = angle(height, ±v)
        return np.arccos(np.clip(np.abs(R[:, :, 2] @ v), 0.0, 1.0))
    a = -u
    h = v - (v @ a) * a
    if np.linalg.norm(h) < 1e-9:
        raise InputError("top-down ideal needs an axis that is not vertical")
    h /= np.linalg.norm(h)
    errs = []
    for sign in (1.0, -1.0):
        hs = sign * h
        ideal = np.stack([a, np.cross(hs, a), hs], axis=1)
        errs.append(rotation_angle_between(ideal[None], R))
    return np.minimum(*errs)


def height_offset(centres: np.ndarray, centroid: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(N,) metres: |offset of grasp centres from the centroid along the axis|."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    return np.abs((c - np.asarray(centroid, dtype=np.float64).reshape(3)) @ _unit(axis, "axis"))


def mean_std(values: np.ndarray) -> dict[str, float | None]:
    """``{"mean", "std"}`` (population std); None when empty."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return {"mean": None, "std": None}
    return {"mean": float(v.mean()), "std": float(v.std())}


def paired_p_value(a: np.ndarray, b: np.ndarray, test: str = "wilcoxon") -> float | None:
    """Two-sided p of a paired test (``wilcoxon`` or ``ttest``); 1.0 if all differences are 0, None if < 2 pairs."""
    from scipy import stats

    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise InputError(f"paired samples differ in length: {a.shape} vs {b.shape}")
    if a.size < 2:
        return None
    if np.allclose(a, b):
        return 1.0
    if test == "wilcoxon":
        return float(stats.wilcoxon(a, b).pvalue)
    if test == "ttest":
        return float(stats.ttest_rel(a, b).pvalue)
    raise InputError(f"unknown paired test {test!r}; use 'wilcoxon' or 'ttest'")


def compare_top1(
    raw_angle_deg: np.ndarray,
    raw_offset_mm: np.ndarray,
    refined_angle_deg: np.ndarray,
    refined_offset_mm: np.ndarray,
    test: str = "wilcoxon",
) -> dict[str, Any]:
    """Table III as JSON: ``{"raw": {"angle_err_deg": {mean, std}, "offset_mm": {...}, "n"}, "refined": {...},
    "p_angle", "p_offset", "test"}`` over paired objects."""
    return {
        "raw": {"angle_err_deg": mean_std(raw_angle_deg), "offset_mm": mean_std(raw_offset_mm),
                "n": len(raw_angle_deg)},
        "refined": {"angle_err_deg": mean_std(refined_angle_deg), "offset_mm": mean_std(refined_offset_mm),
                    "n": len(refined_angle_deg)},
        "p_angle": paired_p_value(raw_angle_deg, refined_angle_deg, test),
        "p_offset": paired_p_value(raw_offset_mm, refined_offset_mm, test),
        "test": test,
    }
