"""The twin's gripper comes in opened to the width the collision gate checked."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from transgrasp.core.grasp import GraspGroup
from transgrasp.core.transform import RigidTransform
from transgrasp.geometry import fit_object_frame
from transgrasp.grasp import score_grasps
from transgrasp.grasp.analytic import cylinder_scene
from transgrasp.grasp.refine import RefineConfig
from transgrasp.grasp.sampler import SideSweepConfig
from transgrasp.trials import grasping
from transgrasp.trials.config import CampaignConfig


@pytest.mark.parametrize("planned_open", [None, 0.08])
def test_execute_candidate_opens_to_the_grasp_width_unless_the_plan_names_one(monkeypatch, planned_open) -> None:
    sc = cylinder_scene(radius_m=0.02, height_m=0.10, n_theta=48, n_axial=40)
    geo = fit_object_frame(sc.cloud, up_hint=sc.table.normal)
    R = np.array([[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]])  # approach +z, closing +x
    g = GraspGroup.from_poses(R, sc.centre[None], widths_m=np.array([0.05]), scores=np.array([0.5]), depths_m=0.02)
    scored = score_grasps(g, sc.cloud, geo, RefineConfig(side_sweep=SideSweepConfig(enabled=False)),
                          scene_points=sc.scene_points, table=sc.table)
    seen: dict[str, Any] = {}

    def fake_run_trial(bodies, target, T_base_grasp, *, width_m, depth_m, config, keep_robot):
        seen.update(width=width_m, open=config.execution.plan.open_width_m)
        return "outcome"

    monkeypatch.setattr(grasping, "run_trial", fake_run_trial)
    cfg = CampaignConfig()
    if planned_open is not None:
        cfg.trial = replace(cfg.trial, execution=replace(cfg.trial.execution,
                                                         plan=replace(cfg.trial.execution.plan,
                                                                      open_width_m=planned_open)))
    rec, out = grasping.execute_candidate([], scored, 0, RigidTransform.identity("cam"), 1, cfg)
    assert out == "outcome" and seen["width"] == pytest.approx(0.05)
    assert seen["open"] == pytest.approx(0.05 if planned_open is None else planned_open)
    assert CampaignConfig().trial.execution.plan.open_width_m is None  # the campaign's own config is untouched
    assert np.isfinite(rec["width_m"])
