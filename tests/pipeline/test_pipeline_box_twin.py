"""A square bottle, end to end: one view -> the box fallback model -> a grasp across two opposite faces ->
executed in the twin."""

from __future__ import annotations

import numpy as np
import pytest
from pipeline_scene import plan_glass_view

from transgrasp.core import RigidTransform
from transgrasp.shape import BoxModel
from transgrasp.sim.bodies import box_body
from transgrasp.sim.trial import run_trial

XY = (0.0, 0.0)  # the twin's bench origin, 0.45 m in front of the arm's shoulder
SIZE = (0.06, 0.06, 0.12)  # a square media bottle (250 ml), glass, empty
MASS_KG = 0.15


def _box_scene(yaw_deg: float):
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    T_world_obj = RigidTransform(R, np.array([XY[0], XY[1], 0.0]), "obj", "world")
    body = box_body(object_id=1, size_m=SIZE, mass_kg=MASS_KG, T_world_obj=T_world_obj)
    import trimesh

    mesh = trimesh.creation.box(extents=SIZE)
    mesh.apply_translation([0.0, 0.0, SIZE[2] / 2])
    mesh.apply_transform(T_world_obj.matrix)
    return body, mesh, R


def _plan(yaw_deg: float):
    body, mesh, R = _box_scene(yaw_deg)
    # the sensor sees the bench well and the glass poorly: only a fifth of the bottle's returns are kept
    frame, res = plan_glass_view(mesh, XY, 0.05)
    return body, R, frame, res


@pytest.mark.slow
@pytest.mark.parametrize("yaw_deg", [25.0, 40.0])
def test_square_bottle_gets_a_box_model_and_a_grasp_across_two_faces(yaw_deg):
    _, R, frame, res = _plan(yaw_deg)
    model = res.objects[0].model
    assert isinstance(model, BoxModel), model
    T = frame.T_base_cam
    # the model in the base frame: upright, the footprint turned like the bottle (modulo a quarter turn)
    axis_base = T.apply_vectors(model.axis[None])[0]
    assert axis_base[2] > np.cos(np.radians(3))
    ew = T.apply_vectors(model.edges[:1])[0]
    err = np.degrees(np.arccos(np.clip(abs(float(ew @ R[:, 0])), 0, 1)))
    assert min(err % 90, 90 - err % 90) < 5.0
    assert model.height_m == pytest.approx(SIZE[2], abs=0.006)  # 320x240: a pixel is ~1.6 mm here
    assert res.status == "ok", res.reasons
    g = res.chosen
    # closing across two opposite faces: the gripper's closing axis (its y) along a face normal, through the axis
    T_cam_grasp = g.pose("grasp")
    closing = T_cam_grasp.rotation[:, 1]
    normals = model.edges
    cos = np.max(np.abs(normals @ closing))
    assert np.degrees(np.arccos(min(cos, 1.0))) < 10.0
    c = T_cam_grasp.translation - model.foot
    radial = c - (c @ model.axis) * model.axis
    assert np.linalg.norm(radial) < 0.005
    assert g.width >= 0.06 - 0.006


@pytest.mark.slow
@pytest.mark.parametrize("yaw_deg", [25.0, 0.0])
def test_square_bottle_grasp_succeeds_in_the_twin(yaw_deg):
    # 0°: one face seen face-on: the returns kept on the top face fix the hidden side (else it is assumed square)
    body, _, frame, res = _plan(yaw_deg)
    assert res.status == "ok", res.reasons
    g = res.chosen
    model = res.objects[0].model
    assert isinstance(model, BoxModel) and not model.square
    np.testing.assert_allclose(model.size_m, SIZE, atol=0.004)
    cos = np.max(np.abs(model.edges @ g.pose("grasp").rotation[:, 1]))
    assert np.degrees(np.arccos(min(cos, 1.0))) < 10.0
    T_base_grasp = frame.T_base_cam @ g.pose("grasp")
    U, _, Vt = np.linalg.svd(T_base_grasp.rotation)
    T_base_grasp = RigidTransform(U @ Vt, T_base_grasp.translation, "grasp", "base")
    out = run_trial([body], 1, T_base_grasp, width_m=g.width, depth_m=g.depth)
    assert out.success, out.to_record()
