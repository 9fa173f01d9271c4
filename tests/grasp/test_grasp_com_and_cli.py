"""Liquid-aware centre of mass in the refiner; the CLI entry points exist and explain themselves."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_toys import side_grasp, stack

from transgrasp.cli import build_parser
from transgrasp.core.errors import InputError
from transgrasp.grasp import RefineConfig, com_on_axis, cylinder_scene, score_grasps, vessel_com
from transgrasp.grasp.config import GraspConfig, load_grasp_config


def test_vessel_com_follows_the_fill_and_moves_the_centroid_optimum() -> None:
    from transgrasp.geometry import fit_object_frame
    from transgrasp.labware import make_vessel

    beaker = make_vessel("beaker_100ml")
    sc = cylinder_scene(radius_m=beaker.max_outer_radius_m, height_m=beaker.height_m, n_theta=40, n_axial=30)
    geo = fit_object_frame(sc.cloud, up_hint=sc.table.normal)
    empty, half = vessel_com(geo, beaker, 0.0), vessel_com(geo, beaker, 0.5)
    # the CoM lies on the axis at the labware's CoM height above the bottom
    bottom = geo.centroid - geo.axis * geo.height / 2
    np.testing.assert_allclose((half - bottom) @ geo.axis, beaker.mass_properties(0.5).com_m[2], atol=1e-9)
    assert (half - bottom) @ geo.axis < (empty - bottom) @ geo.axis  # half full: lower CoM
    np.testing.assert_allclose(com_on_axis(geo, 0.0), bottom)
    # with the liquid-aware CoM the best S_centroid grasp moves down to the CoM height
    heights = np.linspace(-0.02, 0.02, 9)
    g = stack([side_grasp(geo.centroid + h * geo.axis) for h in heights])
    s = score_grasps(g, sc.cloud, geo, RefineConfig(top_k=None), table=sc.table, com=half)
    best_h = heights[int(np.argmax(s.components["centroid"]))]
    assert best_h == pytest.approx((half - geo.centroid) @ geo.axis, abs=0.003)
    with pytest.raises(InputError, match="fill"):
        vessel_com(geo, beaker, 1.5)
    with pytest.raises(InputError, match="mass_properties"):
        vessel_com(geo, object(), 0.5)


def test_config_presets_load(tmp_path) -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "configs"
    for name in ("grasp_default.yaml", "grasp_exhaustive.yaml"):
        cfg = load_grasp_config(root / name)
        assert isinstance(cfg, GraspConfig) and cfg.sampler.gripper is cfg.gripper is cfg.refine.gripper
    assert load_grasp_config(root / "grasp_exhaustive.yaml").refine.top_k is None
    bad = tmp_path / "bad.yaml"
    bad.write_text("refine:\n  sigma_radial: 0.01\n")
    with pytest.raises(InputError, match="valid keys"):
        load_grasp_config(bad)


def test_cli_commands_registered() -> None:
    parser = build_parser()
    help_text = parser.format_help()
    assert "calibrate" in help_text
    args = parser.parse_args(["eval", "grasp", "--data", "d", "--out", "o.json", "--depth", "raw"])
    assert args.depth == "raw" and callable(args.func)
    args = parser.parse_args(["calibrate", "--labels", "l.csv", "--out", "w.json"])
    assert args.method == "linear"
