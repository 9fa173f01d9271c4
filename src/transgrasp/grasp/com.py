"""Centre of mass of a vessel in the camera frame, liquid included when the fill is known.

Convention
----------
The vessel's own frame has its origin at the centre of the outer bottom and +z along the
symmetry axis (labware convention). The fitted :class:`~transgrasp.geometry.ObjectGeometry`
gives the axis (pointing up) and the centroid at mid-height, so the bottom centre is
``centroid − axis · height/2`` and a CoM at height ``h`` above the bottom is
``bottom + axis · h``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.geometry import ObjectGeometry

__all__ = ["com_on_axis", "vessel_com"]


def com_on_axis(geometry: ObjectGeometry, com_height_m: float) -> np.ndarray:
    """(3,) point on the fitted axis ``com_height_m`` above the object's bottom, in ``geometry.frame``."""
    if not np.isfinite(com_height_m):
        raise InputError(f"com_height_m must be finite, got {com_height_m}")
    axis = np.asarray(geometry.axis, dtype=np.float64)
    bottom = np.asarray(geometry.centroid, dtype=np.float64) - axis * geometry.height / 2
    return bottom + axis * float(com_height_m)


def _com_height(props: Any) -> float:
    for name in ("com_m", "com", "center_of_mass", "centre_of_mass", "com_vessel_m"):
        value = props.get(name) if isinstance(props, dict) else getattr(props, name, None)
        if value is not None:
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            return float(v[-1]) if v.size == 3 else float(v[0])
    raise InputError(f"mass properties {type(props).__name__} carry no centre of mass (expected .com_m)")


def vessel_com(geometry: ObjectGeometry, vessel: Any, fill: float) -> np.ndarray:
    """Liquid-aware CoM: ``vessel.mass_properties(fill)``'s CoM height placed on the fitted axis.

    Args:
        geometry: the fitted object frame (camera frame).
        vessel: a :mod:`transgrasp.labware` vessel (anything with ``mass_properties(fill)`` whose
            result has a CoM in the vessel frame, z up from the bottom).
        fill: fill fraction in [0, 1].
    """
    if not 0.0 <= fill <= 1.0:
        raise InputError(f"fill must be a fraction in [0, 1], got {fill}")
    if not hasattr(vessel, "mass_properties"):
        raise InputError(f"{type(vessel).__name__} has no mass_properties(fill); pass a transgrasp.labware vessel")
    return com_on_axis(geometry, _com_height(vessel.mass_properties(fill)))
