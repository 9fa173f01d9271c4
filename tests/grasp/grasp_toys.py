"""Grasp-test helpers: hand-built grasps on the analytic scenes."""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.grasp import GraspGroup
from transgrasp.grasp.refine import RefineConfig
from transgrasp.grasp.sampler import SideSweepConfig


def side_grasp(
    centre: np.ndarray,
    *,
    approach: tuple[float, float, float] = (0.0, 0.0, 1.0),
    closing: tuple[float, float, float] = (1.0, 0.0, 0.0),
    width_m: float = 0.07,
    depth_m: float = 0.02,
    score: float = 0.5,
) -> GraspGroup:
    """One grasp from the camera side (approach +z), closing along x unless given."""
    a = np.asarray(approach, dtype=np.float64)
    a /= np.linalg.norm(a)
    c = np.asarray(closing, dtype=np.float64)
    c = c - (c @ a) * a
    c /= np.linalg.norm(c)
    R = np.stack([a, c, np.cross(a, c)], axis=1)[None]
    return GraspGroup.from_poses(R, np.asarray(centre, dtype=np.float64)[None], widths_m=np.array([width_m]),
                                 scores=np.array([score]), depths_m=depth_m)


def stack(groups: list[GraspGroup]) -> GraspGroup:
    return GraspGroup(np.concatenate([g.array for g in groups]), "cam")


def given_only(**kw: Any) -> RefineConfig:
    """A RefineConfig that scores exactly the candidates handed in (the side sweep off): tests of the scoring."""
    kw.setdefault("side_sweep", SideSweepConfig(enabled=False))
    return RefineConfig(**kw)
