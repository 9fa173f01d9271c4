"""Labware vessels (:mod:`transgrasp.labware`) as MuJoCo bodies: the one builder of the twin and of synth's settling.

Convention
----------
The labware object frame is the twin's ``obj`` frame: origin at the centre of the outer bottom,
+z up along the axis, metres.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.sim.bodies import ConvexPiece, SimBody

__all__ = ["vessel_body", "vessel_to_body"]


def vessel_to_body(
    vessel: Any,
    *,
    object_id: int,
    fill_fraction: float,
    T_world_obj: RigidTransform,
    name: str | None = None,
    with_visual: bool = False,
    sectors: int = 12,
    tol_m: float = 1e-3,
    mass: Any = None,
) -> SimBody:
    """A :class:`SimBody` of ``vessel`` filled to ``fill_fraction`` (of its nominal capacity).

    Collision: the vessel's convex pieces (exact wall thickness, base) around ``sectors`` sectors; 12
    sectors (a circumscribed 12-gon deviates ≤ 3.5% of the radius from the wall, 0.9 mm on a 100 ml
    beaker) halve the step time against labware's default 20 with no visible change in grasp outcomes.
    ``tol_m`` is the profile tolerance of the wall bands (labware's default 0.3 mm; 1 mm here, like the
    polygon's deviation). Mass: glass + liquid as one
    rigid body (``vessel.mass_properties(fill)``); the liquid's free surface (radius, depth, freeboard)
    is kept for the slosh model.

    ``mass``: the glass-plus-liquid :class:`~transgrasp.labware.vessel.MassProperties` of a liquid that is not the
    upright one ``vessel.mass_properties(fill)`` describes (synth's lying vessels, levelled in the world); the
    free-surface fields then stay 0, as they describe an upright liquid.
    """
    if not 0.0 <= fill_fraction <= 1.0:
        raise InputError(f"fill_fraction must be in [0, 1], got {fill_fraction}")
    pieces = tuple(
        ConvexPiece(np.asarray(p.vertices_m, dtype=np.float64), str(p.name))
        for p in vessel.collision_pieces(sectors=sectors, tol_m=tol_m)
    )
    mp = vessel.mass_properties(fill_fraction) if mass is None else mass
    upright_liquid = mass is None and fill_fraction > 0
    liquid_top = float(vessel.liquid_height_m(fill_fraction)) if upright_liquid else 0.0
    depth = liquid_top - float(vessel.inner_bottom_m) if upright_liquid else 0.0
    radius = float(vessel.inner_radius_at(liquid_top)) if depth > 0 else 0.0
    vis_v = vis_f = None
    if with_visual:
        mesh = vessel.glass_mesh()
        vis_v, vis_f = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    return SimBody(
        name=name or str(vessel.name),
        object_id=int(object_id),
        pieces=pieces,
        mass_kg=float(mp.mass_kg),
        com_obj=np.asarray(mp.com_m, dtype=np.float64),
        inertia_obj=np.asarray(mp.inertia_kg_m2, dtype=np.float64),
        T_world_obj=T_world_obj,
        visual_vertices_obj=vis_v,
        visual_faces=vis_f,
        friction=0.4,
        fill_fraction=float(fill_fraction),
        liquid_radius_m=radius if depth > 0 else 0.0,
        liquid_depth_m=max(depth, 0.0),
        rim_height_m=float(vessel.rim_height_m),
        freeboard_m=float(vessel.spill_margin_m(fill_fraction)) if depth > 0 else 0.0,
        meta={
            "kind": str(vessel.kind),
            "vessel": vessel.to_dict(),
            "max_outer_radius_m": float(vessel.max_outer_radius_m),
            "height_m": float(vessel.height_m),
        },
    )


def vessel_body(
    name: str,
    object_id: int = 1,
    *,
    fill_fraction: float = 0.5,
    xy_m: tuple[float, float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    rng: Any = None,
    with_visual: bool = False,
) -> SimBody:
    """A catalogue vessel (``transgrasp.labware.make_vessel(name, rng)``) standing upright at ``xy_m`` on the table."""
    from transgrasp.labware import make_vessel

    vessel = make_vessel(name, rng)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T = RigidTransform(R, np.array([xy_m[0], xy_m[1], 0.0]), "obj", "world")
    return vessel_to_body(
        vessel, object_id=object_id, fill_fraction=fill_fraction, T_world_obj=T, with_visual=with_visual
    )
