"""A lying vessel, end to end: one view -> a lying one-view model -> a top grasp -> executed in the twin."""

from __future__ import annotations

import numpy as np
import pytest
from pipeline_scene import plan_glass_view

from transgrasp.core import RigidTransform
from transgrasp.labware.catalogue import make_vessel
from transgrasp.sim.labware_adapter import vessel_to_body
from transgrasp.sim.trial import run_trial

XY = (0.0, 0.0)  # the twin's bench origin, 0.45 m in front of the arm's shoulder


def _lying_scene(yaw_deg: float):
    vessel = make_vessel("test_tube_25x150")
    r = float(vessel.outer_radius_at(0.5 * vessel.height_m))
    # the tube's axis (its z) horizontal, turned by yaw about the vertical, resting on its wall
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    Ry = np.array([[0, 0, 1.0], [0, 1, 0], [-1.0, 0, 0]])  # obj z -> world x
    R = Rz @ Ry
    t = np.array([XY[0], XY[1], r]) - R @ np.array([0, 0, 0.5 * vessel.height_m])
    T_world_obj = RigidTransform(R, t, "obj", "world")
    body = vessel_to_body(vessel, object_id=1, fill_fraction=0.0, T_world_obj=T_world_obj)
    mesh = vessel.glass_mesh().copy()
    mesh.apply_transform(T_world_obj.matrix)
    return body, mesh


@pytest.mark.slow
@pytest.mark.parametrize("yaw_deg", [90.0, 30.0])
def test_lying_test_tube_gets_a_top_grasp_that_succeeds_in_the_twin(yaw_deg):
    body, mesh = _lying_scene(yaw_deg)
    # the sensor sees the bench well and the glass poorly: only a fifth of the tube's returns are kept
    frame, res = plan_glass_view(mesh, XY, 0.01)
    model = res.objects[0].model
    assert model is not None and getattr(model, "pose", None) == "lying", model
    axis_base = frame.T_base_cam.apply_vectors(model.axis[None])[0]
    assert abs(axis_base[2]) < np.sin(np.radians(5))  # horizontal
    assert res.status == "ok", res.reasons
    g = res.chosen
    T_base_grasp = frame.T_base_cam @ g.pose("grasp")
    assert T_base_grasp.rotation[2, 0] < -0.8  # approach from above
    U, _, Vt = np.linalg.svd(T_base_grasp.rotation)
    T_base_grasp = RigidTransform(U @ Vt, T_base_grasp.translation, "grasp", "base")
    out = run_trial([body], 1, T_base_grasp, width_m=g.width, depth_m=g.depth)
    assert out.success, out.to_record()
