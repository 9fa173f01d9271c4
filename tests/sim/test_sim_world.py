"""Generated MJCF compiles and steps without warnings; settling leaves nothing floating or interpenetrating."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.sim import (
    SettleError,
    WorldConfig,
    build_world_xml,
    compile_world,
    cup_body,
    settle,
    settle_bodies,
    warnings_of,
)
from transgrasp.sim.bodies import ConvexPiece, SimBody, box_body, box_vertices


def _pose(xyz, axis=(0, 0, 1), angle=0.0) -> RigidTransform:
    return RigidTransform(axis_angle_to_matrix(axis, angle), xyz, "obj", "world")


def _worlds() -> dict[str, str]:
    one = [cup_body("beaker", 1, fill_fraction=0.5)]
    clutter = [
        cup_body("beaker", 1, T_world_obj=_pose([0.0, 0.0, 0.0])),
        cup_body("tall", 2, radius_m=0.017, height_m=0.1, T_world_obj=_pose([0.08, 0.02, 0.0])),
        cup_body("lying", 3, fill_fraction=0.0, T_world_obj=_pose([-0.05, 0.09, 0.0262], (1, 0, 0), np.pi / 2)),
    ]
    box = SimBody(
        "box",
        9,
        (ConvexPiece(box_vertices([0.02, 0.03, 0.01]), "box"),),
        0.05,
        np.zeros(3),
        np.diag([1.9e-5, 8.3e-6, 2.1e-5]),
        _pose([0.1, -0.1, 0.01]),
    )
    return {
        "single_with_gripper": build_world_xml(one),
        "clutter_with_gripper": build_world_xml([*clutter, box]),
        "settle_scene": build_world_xml(clutter, WorldConfig(with_gripper=False)),
        "empty_bench": build_world_xml([]),
    }


@pytest.mark.parametrize("name", list(_worlds()))
def test_every_generated_world_compiles_and_steps_with_zero_warnings(name: str) -> None:
    model, data = compile_world(_worlds()[name])
    for _ in range(250):
        mujoco.mj_step(model, data)
    assert warnings_of(data) == {}
    assert np.all(np.isfinite(data.qpos))
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == pytest.approx(10.0)
    assert model.opt.timestep == pytest.approx(0.002)


def test_generated_mjcf_is_named_and_separates_visual_from_collision() -> None:
    root = ET.fromstring(_worlds()["clutter_with_gripper"])
    sections = {
        "worldbody": ("body", "joint", "freejoint", "geom"),
        "actuator": ("position",),
        "equality": ("weld", "joint"),
        "tendon": ("fixed",),
        "asset": ("mesh",),
    }
    for section, tags in sections.items():
        for tag in tags:
            for el in root.find(section).iter(tag):
                assert el.get("name"), f"unnamed <{tag}> in <{section}>"
    classes = {el.get("class") for el in root.iter("default") if el.get("class")}
    assert {"visual", "collision", "glass", "pad", "table"} <= classes
    geoms = list(root.find("worldbody").iter("geom"))
    assert all(g.get("class") for g in geoms)


def test_pad_friction_and_grip_force_limit_reach_the_model() -> None:
    model, _ = compile_world(_worlds()["single_with_gripper"])
    pad = model.geom("pad_left").id
    assert model.geom_friction[pad][0] == pytest.approx(0.8)
    assert model.geom_condim[pad] == 4
    grip = model.actuator("grip").id
    assert model.actuator_forcerange[grip][1] == pytest.approx(20.0)
    # Stroke: each finger slides 45 mm, 90 mm together.
    assert model.jnt_range[model.joint("finger_left_slide").id][1] == pytest.approx(0.045)


def test_body_validation_rejects_bad_mass_properties() -> None:
    piece = ConvexPiece(box_vertices([0.01, 0.01, 0.01]))
    with pytest.raises(InputError, match="triangle inequality"):
        SimBody("bad", 1, (piece,), 0.1, np.zeros(3), np.diag([1e-6, 1e-6, 1e-4]), _pose([0, 0, 0]))
    with pytest.raises(InputError, match="mass_kg"):
        SimBody("bad", 1, (piece,), 0.0, np.zeros(3), np.eye(3) * 1e-6, _pose([0, 0, 0]))
    with pytest.raises(InputError, match="coplanar"):
        ConvexPiece(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]))
    with pytest.raises(InputError, match="unique"):
        build_world_xml([cup_body("a", 1), cup_body("a", 1)])


def test_cup_mass_matches_hand_computed_glass_and_water() -> None:
    cup = cup_body("beaker", 1, fill_fraction=0.5)
    r, h, w, b = 0.0255, 0.07, 0.0015, 0.003
    glass = 2230 * (np.pi * (r**2 - (r - w) ** 2) * (h - b) + np.pi * r**2 * b)
    water = 1000 * np.pi * (r - w) ** 2 * 0.5 * (h - b)
    assert cup.mass_kg == pytest.approx(glass + water, rel=1e-9)
    assert 0.04 < glass < 0.07


def test_settled_bodies_rest_on_the_table_without_penetration() -> None:
    bodies = [
        cup_body("a", 1, T_world_obj=_pose([0.0, 0.0, 0.05])),
        cup_body("b", 2, T_world_obj=_pose([0.1, 0.0, 0.08], (1, 0, 0), 1.4)),
        cup_body("c", 3, T_world_obj=_pose([-0.1, 0.05, 0.03], (0, 1, 0), 0.2)),
    ]
    res = settle(bodies, seconds=3.0)
    assert res.settled and res.warnings == {}
    assert res.max_penetration_m < 0.001
    assert all(res.at_rest) and all(res.supported) and all(res.on_table)
    # The upright cup falls 5 cm and stands on its base: origin (base centre) at z = 0, axis vertical.
    assert res.poses[0].translation[2] == pytest.approx(0.0, abs=5e-4)
    assert res.poses[0].rotation[2, 2] == pytest.approx(1.0, abs=1e-3)
    # The cup dropped nearly on its side lies on its wall: axis horizontal, centre at the outer radius.
    p1 = bodies[1].with_pose(res.poses[1])
    assert abs(res.poses[1].rotation[2, 2]) < 0.05
    assert p1.vertices_world()[:, 2].min() == pytest.approx(0.0, abs=1e-3)
    poses = settle_bodies(bodies, seconds=3.0)
    assert np.allclose(poses[2].translation, res.poses[2].translation)


def test_settle_rejects_interpenetrating_start_and_reports_unsettled() -> None:
    a = cup_body("a", 1, T_world_obj=_pose([0.0, 0.0, 0.0]))
    b = cup_body("b", 2, T_world_obj=_pose([0.02, 0.0, 0.0]))
    with pytest.raises(InputError, match="interpenetrating"):
        settle([a, b])
    falling = cup_body("high", 1, T_world_obj=_pose([0.0, 0.0, 1.0]))
    with pytest.raises(SettleError, match=r"still moving|no support"):
        settle_bodies([falling], seconds=0.05)


def test_tilt_from_quaternions_matches_the_rotation_angle() -> None:
    from transgrasp.core.transform import matrix_to_quat
    from transgrasp.sim.criteria import tilt_deg

    for axis, angle in (((1, 0, 0), 0.3), ((0, 1, 0), 1.2), ((1, 1, 0), 2.5), ((0, 0, 1), 1.0)):
        R = axis_angle_to_matrix(axis, angle)
        expected = 0.0 if axis == (0, 0, 1) else np.degrees(angle)  # a turn about z does not tilt the axis
        assert tilt_deg(matrix_to_quat(R)) == pytest.approx(expected, abs=1e-9)


def test_sim_presets_load_into_the_config_tree() -> None:
    from pathlib import Path

    from transgrasp.core.config import load_yaml, to_dict
    from transgrasp.trials.config import CampaignConfig

    configs = Path(__file__).resolve().parents[2] / "configs"
    assert to_dict(load_yaml(CampaignConfig, configs / "sim_default.yaml")) == to_dict(CampaignConfig())
    strict = load_yaml(CampaignConfig, configs / "sim_strict.yaml")
    assert strict.trial.criteria.grasp_slip_mm == 2.0 and strict.trial.grip_force_n == 5.0


def test_box_body_is_a_thin_glass_box_on_its_base():
    b = box_body("cube", 4, size_m=(0.1, 0.1, 0.1), mass_kg=1.0)
    # a thin-walled cube of side a and mass m: I = 5 m a^2 / 18 about every axis through its centre
    np.testing.assert_allclose(b.inertia_obj, np.eye(3) * 5 * 0.01 / 18, atol=1e-12)
    np.testing.assert_allclose(b.com_obj, [0.0, 0.0, 0.05])
    v = b.pieces[0].vertices_obj
    np.testing.assert_allclose(v.min(axis=0), [-0.05, -0.05, 0.0])
    np.testing.assert_allclose(v.max(axis=0), [0.05, 0.05, 0.1])
    assert b.meta["kind"] == "box" and b.friction == pytest.approx(0.4)
    with pytest.raises(InputError):
        box_body(size_m=(0.06, 0.0, 0.12))
