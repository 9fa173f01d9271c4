"""Camera conventions of the Mitsuba renderer, checked against hand-computed projections."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.camera import d435_intrinsics, look_at, parse_resolution
from transgrasp.synth.render import RenderPiece, render_ground_truth, select_variant, spp_grid

DIFFUSE = {"type": "diffuse"}


def _piece(name: str, oid: int, mesh: trimesh.Trimesh) -> RenderPiece:
    return RenderPiece(name, oid, np.asarray(mesh.vertices), np.asarray(mesh.faces), DIFFUSE)


def _cam_at_origin() -> RigidTransform:
    return RigidTransform(np.eye(3), np.zeros(3), from_frame="cam", to_frame="world")


def test_parse_resolution_rejects_bad_sizes() -> None:
    assert parse_resolution("640x480") == (640, 480)
    for bad in ("0x480", "640x0", "640", "ax480", "-1x5"):
        with pytest.raises(InputError, match="resolution"):
            parse_resolution(bad)


def test_convention_d435_intrinsics_scale_with_pixel_centres() -> None:
    intr = d435_intrinsics(320, 240)
    assert intr.fx == pytest.approx(307.5) and intr.fy == pytest.approx(307.5)
    assert intr.cx == pytest.approx(159.5) and intr.cy == pytest.approx(119.5)  # (319.5 + 0.5) / 2 - 0.5


def test_spp_grid_factorises() -> None:
    assert spp_grid(64) == (8, 8)
    assert spp_grid(32) == (8, 4)
    assert spp_grid(7) == (7, 1)
    with pytest.raises(InputError):
        spp_grid(0)


def test_convention_point_renders_at_projected_pixel_with_offset_principal_point() -> None:
    select_variant()
    intr = CameraIntrinsics(fx=70.0, fy=70.0, cx=31.0, cy=25.0, width=80, height=60)
    p = np.array([0.06, -0.04, 0.8])
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.012)
    ball.apply_translation(p)
    wall = trimesh.creation.box([3.0, 3.0, 0.01])
    wall.apply_translation([0, 0, 2.0])
    gt = render_ground_truth([_piece("wall", 0, wall), _piece("ball", 5, ball)], intr, _cam_at_origin())
    vs, us = np.nonzero(gt.instance_ids == 5)
    u_exp, v_exp = 70.0 * p[0] / p[2] + 31.0, 70.0 * p[1] / p[2] + 25.0  # 36.25, 21.5
    assert abs(us.mean() - u_exp) < 0.35 and abs(vs.mean() - v_exp) < 0.35
    # planar depth of the wall's front face (z = 1.995) at every wall pixel, normals face the camera
    wall_px = gt.instance_ids == 0
    # (a ray exactly through the shared diagonal of the face's two triangles may slip to the back face)
    assert np.mean(np.abs(gt.depth_m[wall_px] - 1.995) < 1e-4) > 0.995
    assert np.mean(np.all(np.abs(gt.normals_cam[wall_px] - [0.0, 0.0, -1.0]) < 1e-4, axis=-1)) > 0.995
    # the ball's nearest point is at z = 0.8 - 0.012 along its centre ray
    assert gt.depth_m[gt.instance_ids == 5].min() == pytest.approx(p[2] - 0.012 * p[2] / np.linalg.norm(p), abs=2e-3)


def test_look_at_points_z_at_target_and_image_up_is_world_up() -> None:
    T = look_at(np.array([0.0, -0.5, 0.5]), np.zeros(3))
    z = T.rotation[:, 2]
    assert np.allclose(z, np.array([0.0, 0.5, -0.5]) / np.sqrt(0.5))
    assert T.rotation[:, 1] @ np.array([0.0, 0.0, 1.0]) < 0  # +y (image down) points down in the world


def test_scalar_fallback_variant_renders_the_same_ground_truth() -> None:
    intr = CameraIntrinsics(fx=70.0, fy=70.0, cx=40.0, cy=28.0, width=80, height=60)
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    ball.apply_translation([0.02, 0.0, 0.7])
    pieces = [_piece("ball", 3, ball)]
    try:
        assert select_variant("scalar_rgb", "scalar_rgb") == "scalar_rgb"
        scalar = render_ground_truth(pieces, intr, _cam_at_origin())
    finally:
        select_variant()
    fast = render_ground_truth(pieces, intr, _cam_at_origin())
    both = (scalar.instance_ids == 3) & (fast.instance_ids == 3)
    either = (scalar.instance_ids == 3) | (fast.instance_ids == 3)
    assert both.sum() > 50 and (either & ~both).sum() <= 3  # rays grazing the silhouette may differ
    assert np.abs(scalar.depth_m[both] - fast.depth_m[both]).max() < 1e-4
