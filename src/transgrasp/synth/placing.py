"""Placing objects on the bench: random non-overlapping poses, then MuJoCo settling (:mod:`transgrasp.sim`)."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.synth.objects import SceneObject

__all__ = ["LYING_UP_OBJ", "place_objects"]


def _all_vertices(obj: SceneObject) -> np.ndarray:
    """Render and collision vertices of an object (object frame)."""
    parts = [p.vertices_world for p in obj.pieces_obj] + [p.vertices_obj for p in obj.sim_body.pieces]
    return np.concatenate(parts)


def _lying_rotation() -> np.ndarray:
    """Rotation laying an object on its side (its axis along world x); the world's up is then -x in "obj"."""
    return axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.pi / 2)


#: The world's up in the frame of an object laid down by :func:`place_objects` (see ``_lying_rotation``).
LYING_UP_OBJ = np.array([-1.0, 0.0, 0.0])


def place_objects(rng: np.random.Generator, objects: list[SceneObject], spread_m: float,
                  settle_seconds: float, timings: dict[str, float] | None = None) -> list[SceneObject]:
    """Random non-overlapping poses on the table, then MuJoCo settling (``transgrasp.sim.settle``).

    Footprints are discs (lying objects: their bounding disc on the table); positions are
    drawn in a disc of radius ``spread_m`` and rejected on overlap, 2 mm apart at least.
    Settling starts 1 mm above the table and returns the resting poses; a body that rolled
    off the bench is dropped from the scene.
    """
    from transgrasp.sim import settle

    placed: list[tuple[np.ndarray, float]] = []
    posed: list[SceneObject] = []
    for obj in objects:
        yaw = axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), rng.uniform(0, 2 * np.pi))
        R = yaw if obj.upright else yaw @ _lying_rotation()
        v = _all_vertices(obj) @ R.T
        centre = 0.5 * (v[:, :2].min(axis=0) + v[:, :2].max(axis=0))
        radius = float(np.linalg.norm(v[:, :2] - centre, axis=1).max())
        lift = float(-v[:, 2].min())
        for _attempt in range(60):
            xy = rng.uniform(-1, 1, 2) * spread_m
            if np.hypot(*xy) > spread_m:
                continue
            if all(np.hypot(*(xy - c)) > radius + r + 0.002 for c, r in placed):
                break
        else:
            continue  # no room left on the bench for this one
        placed.append((xy, radius))
        T = RigidTransform(R, np.array([xy[0] - centre[0], xy[1] - centre[1], lift + 0.001]), from_frame="obj",
                           to_frame="world")
        posed.append(replace(obj, T_world_obj=T, sim_body=obj.sim_body.with_pose(T)))
    if not posed:
        return posed
    if settle_seconds > 0:
        t0 = time.perf_counter()
        result = settle([o.sim_body for o in posed], seconds=settle_seconds)
        if timings is not None:
            timings["settle_s"] = time.perf_counter() - t0
        posed = [replace(o, T_world_obj=T, sim_body=o.sim_body.with_pose(T))
                 for o, T, on in zip(posed, result.poses, result.on_table) if on and T.translation[2] > -0.01]
    return posed
