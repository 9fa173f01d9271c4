"""The paper's liquid transport test (Sec. IV-E): a lone vessel at a fill, grasped from its ground-truth view and
carried in the twin, the slosh model fed the executed trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.sim.trial import TrialOutcome
from transgrasp.sim.views import raycast_depth
from transgrasp.trials.config import CampaignConfig
from transgrasp.trials.grasping import execute_candidate, failed_outcome, pick_candidate

__all__ = ["LIQUID_VESSELS", "LiquidTrial", "gt_view", "liquid_trial"]

LIQUID_VESSELS = ("erlenmeyer_50ml", "reagent_bottle_100ml")


@dataclass
class LiquidTrial:
    """One liquid transport trial: the issue's ``liquid.json`` row plus the outcome."""

    vessel: str
    fill: float
    outcome: TrialOutcome
    spill_accel_ms2: float | None
    grasp: dict[str, Any] | None

    def to_record(self) -> dict[str, Any]:
        """The ``liquid.json`` row; ``spilled`` is None when the carry never happened (see ``details``)."""
        liquid = next((s for s in self.outcome.evaluation.stages if s.stage == "liquid"), None)
        spilled = None if liquid is None else (not liquid.ok)
        return {
            "vessel": self.vessel,
            "fill": float(self.fill),
            "spilled": spilled,
            "margin_m": self.outcome.evaluation.spill_margin_m,
            "spill_accel_ms2": self.spill_accel_ms2,
            "slip_mm": _finite(self.outcome.evaluation.slip_mm),
        }

    def details(self) -> dict[str, Any]:
        """Reason, stages, grasp and timings of the trial."""
        return {"vessel": self.vessel, "fill": float(self.fill), "grasp": self.grasp, **self.outcome.to_record()}


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def liquid_trial(
    vessel_name: str,
    fill: float,
    *,
    transport_m: float = 0.30,
    velocity_mps: float = 0.5,
    acceleration_mps2: float = 1.0,
    seed: int = 0,
    cfg: CampaignConfig | None = None,
    keep_robot: bool = False,
) -> LiquidTrial:
    """The paper's transport test: a lone upright vessel at ``fill``, grasped by the refined grasp computed
    from its ground-truth view, carried ``transport_m`` horizontally at ``velocity_mps`` / ``acceleration_mps2``.

    The planner is told *not* to slow the transport for the liquid (the test is whether this motion
    spills); the slosh model is fed the executed vessel trajectory from the twin.
    """
    from dataclasses import replace

    from transgrasp.execution.slosh import spill_acceleration
    from transgrasp.geometry import PointCloud, backproject, fit_object_frame
    from transgrasp.grasp import RefineConfig, SamplerConfig, TablePlane, sample_antipodal_grasps, score_grasps
    from transgrasp.labware import make_vessel
    from transgrasp.sim.labware_adapter import vessel_to_body
    from transgrasp.synth.camera import d435_intrinsics, look_at

    cfg = cfg or CampaignConfig()
    vessel = make_vessel(vessel_name)
    T_world_obj = RigidTransform(np.eye(3), np.zeros(3), "obj", "world")
    body = vessel_to_body(vessel, object_id=1, fill_fraction=fill, T_world_obj=T_world_obj)
    if body.liquid_depth_m <= 0:
        raise InputError(f"fill {fill} leaves no liquid in {vessel_name}; use a fill in (0, 1]")
    intr = d435_intrinsics(cfg.width, cfg.height)
    # An eye-in-hand view from the robot's side, 0.55 m away, 40° above the table.
    T_world_cam = look_at(np.array([-0.42, 0.0, 0.40]), np.array([0.0, 0.0, 0.5 * vessel.height_m]))
    depth, ids = gt_view([(1, vessel.glass_mesh())], intr, T_world_cam)
    mask = (ids == 1) & (depth > 0)
    pts = backproject(depth, intr, mask=mask)
    table = TablePlane.from_base_height(
        0.0, RigidTransform(T_world_cam.rotation, T_world_cam.translation, "cam", "base")
    )
    cloud = PointCloud(pts, frame="cam").with_knn_normals()
    geometry = fit_object_frame(cloud, up_hint=table.normal)
    scene_pts = backproject(depth, intr, mask=depth > 0)
    if len(scene_pts) > cfg.max_scene_points:
        scene_pts = scene_pts[np.random.default_rng(seed).choice(len(scene_pts), cfg.max_scene_points, replace=False)]
    grasps = sample_antipodal_grasps(
        cloud, SamplerConfig(n_seeds=cfg.n_seeds, seed=int(seed)), scene_points=scene_pts, table=table, object_id=1
    )
    radius, depth_l, freeboard = body.liquid_radius_m, body.liquid_depth_m, body.freeboard_m
    a_spill = spill_acceleration(radius, depth_l, freeboard, distance_m=transport_m, max_velocity_mps=velocity_mps)
    spill_a = None if not np.isfinite(a_spill) else float(a_spill)
    if len(grasps) == 0:
        return LiquidTrial(vessel_name, fill, failed_outcome("grasp", "the sampler found no candidate"), spill_a, None)
    scored = score_grasps(grasps, cloud, geometry, RefineConfig(), scene_points=scene_pts, table=table)
    i, why = pick_candidate(scored, "refined")
    if i is None:
        return LiquidTrial(vessel_name, fill, failed_outcome("grasp", why), spill_a, None)
    ex = cfg.trial.execution
    jerk = ex.limits.max_jerk_mps3 * acceleration_mps2 / ex.limits.max_acceleration_mps2
    ex = replace(
        ex,
        limits=replace(
            ex.limits, max_velocity_mps=velocity_mps, max_acceleration_mps2=acceleration_mps2, max_jerk_mps3=jerk
        ),
        plan=replace(ex.plan, transport_m=transport_m),
        slosh=replace(ex.slosh, limit_acceleration=False, margin_m=0.0),
    )
    # The planner must not slow this motion down, so its own slosh check is moot: the twin's liquid stage
    # judges the spill from the executed trajectory.
    trial_cfg = replace(cfg.trial, execution=ex, slosh_check_plan=False)
    rec, out = execute_candidate(
        [body], scored, i, T_world_cam, 1, replace(cfg, trial=trial_cfg), keep_robot=keep_robot
    )
    return LiquidTrial(vessel_name, fill, out, spill_a, rec)


def gt_view(
    meshes_world: list[tuple[int, trimesh.Trimesh]],
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    table_half_m: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth depth and ids of meshes on the table: synth's Mitsuba AOV pass (~0.2 s), else ray casting.

    Returns (depth (H, W) float32 metres planar, ids (H, W) int32); same convention as :func:`raycast_depth`.
    """
    try:
        from transgrasp.synth.render import RenderPiece, render_ground_truth, select_variant

        select_variant()
    except ImportError:
        return raycast_depth(meshes_world, intrinsics, T_world_cam)
    diffuse = {"type": "diffuse"}
    h = table_half_m
    table = RenderPiece(
        "table",
        0,
        np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]]),
        np.array([[0, 1, 2], [0, 2, 3]]),
        diffuse,
    )
    pieces = [table] + [
        RenderPiece(
            f"obj{oid}",
            int(oid),
            np.asarray(m.vertices, dtype=np.float64),
            np.asarray(m.faces, dtype=np.int64),
            diffuse,
        )
        for oid, m in meshes_world
    ]
    gt = render_ground_truth(pieces, intrinsics, T_world_cam)
    return np.asarray(gt.depth_m, dtype=np.float32), np.asarray(gt.instance_ids, dtype=np.int32)
