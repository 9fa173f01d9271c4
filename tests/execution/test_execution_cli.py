"""`transgrasp plan` and `transgrasp slosh` end to end, and the YAML presets."""

import json
from pathlib import Path

import numpy as np

from transgrasp.cli import main
from transgrasp.core.config import load_yaml
from transgrasp.core.grasp import GraspGroup
from transgrasp.execution import ExecutionConfig

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_presets_load():
    default = load_yaml(ExecutionConfig, CONFIGS / "execution_default.yaml")
    liquid = load_yaml(ExecutionConfig, CONFIGS / "execution_liquid.yaml")
    assert default.plan.transport_m == 0.20 and liquid.plan.transport_m == 0.30
    assert liquid.limits.max_velocity_mps == 0.5 and liquid.limits.max_acceleration_mps2 == 1.0
    default.validate()


def test_plan_command_fixed_camera(tmp_path, capsys):
    # camera 0.6 m above the table at x = 0.5 looking down (T_base_cam = Ry(180)); grasp 0.52 m ahead of it
    R = np.stack([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]], axis=1)
    GraspGroup.from_poses(R[None], np.array([[0.0, 0.0, 0.52]]), widths_m=np.array([0.05])).save_npy(tmp_path / "g.npy")
    (tmp_path / "T.json").write_text(json.dumps({"matrix": [[-1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, -1, 0.6],
                                                            [0, 0, 0, 1]]}))
    out = tmp_path / "out"
    rc = main(["plan", "--grasps", str(tmp_path / "g.npy"), "--T-base-cam", str(tmp_path / "T.json"),
               "--config", str(CONFIGS / "execution_liquid.yaml"), "--vessel", "reagent_bottle_100ml", "--fill", "0.5",
               "--out", str(out)])
    assert rc == 0
    plan = json.loads((out / "plan.json").read_text())
    assert [s["name"] for s in plan["segments"]][:3] == ["pre_grasp", "approach", "close"]
    grasp_tcp = np.array(plan["segments"][1]["T_base_tool_end"])[:3, 3]
    np.testing.assert_allclose(grasp_tcp, [0.5, 0.0, 0.08], atol=1e-9)  # 0.6 - 0.52 above the table
    assert plan["slosh"]["spilled"] is False and plan["transport_acceleration_mps2"] == 1.0
    traj = np.load(out / "trajectory.npz")
    assert traj["positions_m"].shape == (traj["times_s"].size, 3)
    assert (out / "plan_timeline.png").stat().st_size > 10_000
    assert "no spill" in capsys.readouterr().out


def test_plan_command_bad_input(tmp_path, capsys):
    GraspGroup.from_poses(np.eye(3)[None], np.zeros((1, 3)), widths_m=np.array([0.05])).save_npy(tmp_path / "g.npy")
    assert main(["plan", "--grasps", str(tmp_path / "g.npy"), "--out", str(tmp_path / "o")]) == 2
    assert "T_base_ee" in capsys.readouterr().err
    (tmp_path / "T.txt").write_text("1 0 0\n0 1 0\n")
    assert main(["plan", "--grasps", str(tmp_path / "g.npy"), "--T-base-cam", str(tmp_path / "T.txt"),
                 "--out", str(tmp_path / "o")]) == 2
    assert "4x4" in capsys.readouterr().err


def test_slosh_command_paper_case(tmp_path):
    out = tmp_path / "slosh.json"
    assert main(["slosh", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["vessel"] for r in rows] == ["erlenmeyer_50ml", "reagent_bottle_100ml"]
    assert all(not r["spilled"] and r["margin_m"] > 0.005 for r in rows)
    assert main(["slosh", "--vessel", "beaker_100ml", "--fill", "0.9", "--accel", "5", "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["rows"]
    assert row["spilled"] and row["spill_accel_ms2"] < 5.0 < 50.0
