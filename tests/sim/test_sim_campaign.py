"""Trials on generated scenes, the CLI's files, the liquid test in the twin, meta.json bodies, ray-cast views."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import trimesh

from transgrasp.cli import main
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.transform import RigidTransform
from transgrasp.sim import compile_world, warnings_of
from transgrasp.sim.labware_adapter import vessel_body
from transgrasp.sim.trial import TrialConfig, run_trial
from transgrasp.sim.views import raycast_depth

TRIAL_KEYS = {
    "scene_seed",
    "object_id",
    "strategy",
    "grasp",
    "success",
    "failed_stage",
    "slip_mm",
    "max_tilt_deg",
    "spill_margin_m",
}
STAGES = {None, "perception", "grasp", "transport", "placement", "liquid"}


def test_trials_cli_writes_the_issue_schema_and_a_consistent_summary(tmp_path, capsys) -> None:
    assert main(["trials", "--scenario", "single", "--trials", "1", "--seed", "3", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "trials.json").read_text())
    assert set(data) == {"summary", "trials"}
    assert {t["strategy"] for t in data["trials"]} == {"raw", "refined"}
    for t in data["trials"]:
        assert set(t) == TRIAL_KEYS
        assert t["failed_stage"] in STAGES
        assert t["success"] == (t["failed_stage"] is None)
    for strategy, s in data["summary"].items():
        rows = [t for t in data["trials"] if t["strategy"] == strategy]
        assert s["attempts"] == len(rows) and s["successes"] == sum(t["success"] for t in rows)
        assert s["rate"] == pytest.approx(s["successes"] / s["attempts"])
    details = json.loads((tmp_path / "trials_details.json").read_text())
    assert all(t["mujoco_warnings"] == {} for t in details["trials"])
    assert "single" in capsys.readouterr().out


def test_label_candidates_write_calibration_rows(tmp_path) -> None:
    assert main(["trials", "--label-candidates", "2", "--trials", "1", "--seed", "3", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "labels.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and set(rows[0]) >= {"group", "candidate", "raw", "radial", "angle", "centroid", "anti", "q", "success"}
    assert {r["success"] for r in rows} <= {"0", "1", "True", "False"}
    for r in rows:  # every component is a real number in [0, 1] (computed, not a placeholder)
        for c in ("raw", "radial", "angle", "centroid", "anti", "q"):
            assert 0.0 <= float(r[c]) <= 1.0


def _carry(fill: float, accel: float):
    """A centred side grasp on the 100 ml beaker carried 30 cm at 0.5 m/s and ``accel`` (planner not slowing it)."""
    body = vessel_body("beaker_100ml", 1, fill_fraction=fill)
    cfg = TrialConfig()
    ex = cfg.execution
    ex = replace(
        ex,
        limits=replace(ex.limits, max_acceleration_mps2=accel, max_jerk_mps3=10.0 * accel),
        plan=replace(ex.plan, transport_m=0.30),
        slosh=replace(ex.slosh, limit_acceleration=False, margin_m=0.0),
    )
    grasp = RigidTransform(np.eye(3), [0.0, 0.0, body.com_obj[2]], "grasp", "base")
    return run_trial([body], 1, grasp, width_m=0.052, config=replace(cfg, execution=ex))


def test_paper_transport_keeps_the_liquid_and_a_harsh_one_spills() -> None:
    calm = _carry(0.5, 1.0)
    assert calm.success, calm.evaluation.reason
    assert calm.evaluation.spill_margin_m > 0.005
    harsh = _carry(0.9, 5.0)
    assert harsh.evaluation.failed_stage == "liquid", harsh.evaluation.to_dict()
    assert harsh.evaluation.spill_margin_m < 0


def test_liquid_cli_writes_the_issue_schema(tmp_path) -> None:
    assert main(["trials", "--liquid", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "liquid.json").read_text())
    assert [t["vessel"] for t in data["trials"]] == ["erlenmeyer_50ml", "reagent_bottle_100ml"]
    for t in data["trials"]:
        assert set(t) == {"vessel", "fill", "spilled", "margin_m", "spill_accel_ms2", "slip_mm"}
        assert t["fill"] == 0.5
    # The paper's result: zero spillage at 0.5 m/s and 1.0 m/s^2, and no slip.
    for t in data["trials"]:
        assert t["spilled"] is False and t["margin_m"] > 0.005
        assert t["slip_mm"] < 2.0


def test_bodies_from_a_written_meta_compile_and_match_the_scene(tmp_path) -> None:
    from transgrasp.sim.scenes import bodies_from_meta, world_xml_from_meta
    from transgrasp.synth.config import SynthConfig
    from transgrasp.synth.generate import generate_sample

    sample = generate_sample(
        SynthConfig(), seed=11, index=0, scenario="clutter", width=160, height=120, render_rgb=False
    )
    meta = json.loads(json.dumps(sample.meta))  # exactly what meta.json holds
    bodies = bodies_from_meta(meta)
    assert [b.object_id for b in bodies] == [o["id"] for o in meta["objects"]]
    for b, o in zip(bodies, meta["objects"], strict=True):
        assert np.allclose(b.T_world_obj.matrix, np.asarray(o["T_world_obj"]))
        assert b.mass_kg == pytest.approx(o["mass_kg"], rel=1e-6)
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    model, data = compile_world(world_xml_from_meta(tmp_path))
    for _ in range(100):
        mujoco.mj_step(model, data)
    assert warnings_of(data) == {}
    # world + the objects + mocap target + gripper base + two fingers
    assert model.nbody == 1 + len(bodies) + 4
    assert all(model.body(b.mjcf_name).id > 0 for b in bodies)


def test_raycast_depth_matches_hand_computed_box_top() -> None:
    intr = CameraIntrinsics(fx=100.0, fy=100.0, cx=31.5, cy=23.5, width=64, height=48)
    # Camera 0.5 m above the table looking straight down (OpenCV: z forward = world -z).
    T_world_cam = RigidTransform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 0.5], "cam", "world")
    box = trimesh.creation.box([0.1, 0.1, 0.1])
    box.apply_translation([0.0, 0.0, 0.05])
    depth, ids = raycast_depth([(3, box)], intr, T_world_cam)
    centre = depth[23:25, 31:33]
    assert np.allclose(centre, 0.4, atol=1e-6) and np.all(ids[23:25, 31:33] == 3)
    # The corner pixel misses the box (|x| = 0.5 * 31.5 / 100 > 0.05) and sees the table at 0.5 m.
    assert depth[0, 0] == pytest.approx(0.5, abs=1e-6) and ids[0, 0] == 0
    # Box edge: pixel u sees the top face iff |u - cx| / fx * 0.4 <= 0.05.
    row = ids[24]
    inside = np.abs(np.arange(64) - 31.5) / 100.0 * 0.4 <= 0.05
    assert np.array_equal(row == 3, inside)


def test_trial_seeds_do_not_depend_on_sharding() -> None:
    from transgrasp.core.errors import InputError
    from transgrasp.trials.campaign import parse_shard, trial_seeds

    whole = [trial_seeds(k, 6, 100, 3) for k in range(6)]
    flat = [s for seeds in whole for s in seeds]
    assert len(set(flat)) == len(flat)  # no two trials share a scene
    assert whole[0][0] == 100 and whole[5][0] == 105 and whole[5][1] == 111
    shards = [list(range(i, 6, 3)) for i in range(3)]
    assert sorted(k for sh in shards for k in sh) == list(range(6))
    assert parse_shard("1/3") == (1, 3) and parse_shard(None) == (0, 1)
    with pytest.raises(InputError, match="i/N"):
        parse_shard("three")
    with pytest.raises(InputError, match="0 <= i < N"):
        parse_shard("3/3")
