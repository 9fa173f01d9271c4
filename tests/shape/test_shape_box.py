"""The box fallback: an upright prism's conventions (hand-computed), its one-view fit, and when it is chosen."""

from __future__ import annotations

import numpy as np
import pytest
from test_shape_revolution import K_D435, K, bench_view, standing

from transgrasp.core.errors import InputError
from transgrasp.shape import (
    BoxModel,
    NoModel,
    ObjectModel,
    RevolutionModel,
    ShapeConfig,
    fit_object_model,
    fit_standing_box,
)


def _box(up, foot, yaw_deg, size):
    return BoxModel(axis=up, foot=foot, yaw_rad=np.radians(yaw_deg), size_m=np.asarray(size, float))


def _yaw_error_deg(a: BoxModel, b: BoxModel) -> float:
    """Angle between the two footprints' edge directions, modulo a quarter turn."""
    d = np.degrees(np.arccos(np.clip(abs(float(a.edges[0] @ b.edges[0])), 0, 1)))
    return float(min(d % 90, 90 - d % 90))


def _sides(fit: BoxModel, true: BoxModel) -> np.ndarray:
    """The fitted (width, length) in the true model's order (a quarter turn swaps them)."""
    return fit.size_m[:2] if abs(float(fit.edges[0] @ true.edges[0])) >= np.sqrt(0.5) else fit.size_m[1::-1]


def test_convention_render_front_face_depth_and_normal():
    # axis -y (up in the image), footprint centre 0.5 m ahead, faces square to the camera: the principal ray meets
    # the front face at z = 0.5 - 0.03 with the normal pointing back at the camera (-z)
    # orthonormal_pair(-y) = (-z, x): yaw 90° puts the width along x, the length along z
    m = _box(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.05, 0.5]), 90.0, [0.04, 0.06, 0.10])
    np.testing.assert_allclose(m.edges, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-12)
    t, n = m.intersect(np.array([[0.0, 0.0, 1.0]]))
    assert t[0] == pytest.approx(0.47, abs=1e-12)
    np.testing.assert_allclose(n[0], [0.0, 0.0, -1.0], atol=1e-12)
    depth, normals = m.render(K)
    v, u = 240, 320
    assert depth[v, u] == pytest.approx(0.47, abs=1e-6)
    np.testing.assert_allclose(normals[v, u], [0.0, 0.0, -1.0], atol=1e-6)
    # on the optical axis the side faces are hidden: the front face's edge x = ±0.02 at z = 0.47 is the outline
    u_edge = K.cx + K.fx * 0.02 / 0.47
    assert depth[v, int(np.floor(u_edge))] == pytest.approx(0.47, abs=1e-6)
    assert depth[v, int(np.floor(u_edge)) + 1] == 0
    # seen from above (the same box 0.1 m lower): a ray over the front face's top edge meets the top face,
    # whose normal is the axis
    low = _box(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.15, 0.5]), 90.0, [0.04, 0.06, 0.10])
    t, n = low.intersect(np.array([[0.0, 0.05 / 0.50, 1.0]]))
    assert t[0] == pytest.approx(0.50, abs=1e-9)
    np.testing.assert_allclose(n[0], [0.0, -1.0, 0.0], atol=1e-12)
    assert m.volume_m3() == pytest.approx(0.04 * 0.06 * 0.10)
    assert m.body_radius_m == pytest.approx(0.02) and m.max_radius_m == pytest.approx(0.5 * np.hypot(0.04, 0.06))


def test_surface_covers_all_six_faces_with_outward_normals():
    up = np.array([0.0, 0.0, 1.0])
    m = _box(up, np.zeros(3), 30.0, [0.04, 0.06, 0.10])
    pts, nrm = m.surface(step_m=0.005)
    R = np.stack([*m.edges, up])
    q = pts @ R.T
    half = np.array([0.02, 0.03, 0.05])
    assert np.all(np.abs(q - [0, 0, 0.05]) <= half + 1e-12)
    # each point lies on the face its normal names, and the normal points away from the centre
    assert np.all(((pts - m.centre) * nrm).sum(1) > 0)
    dirs = {tuple(np.round(n, 6)) for n in nrm}
    assert len(dirs) == 6
    on_face = np.abs(np.abs(((q - [0, 0, 0.05]) * (nrm @ R.T)).sum(1)) - (np.abs(nrm @ R.T) @ half)) < 1e-12
    assert on_face.all()


def test_observed_front_seen_back_unseen():
    m = _box(np.array([0.0, -1.0, 0.0]), np.array([0.02, 0.05, 0.5]), 10.0, [0.05, 0.05, 0.10])
    R = np.stack([*m.edges, m.axis])
    centres, normals = [], []
    for k, half in enumerate([0.025, 0.025, 0.05]):
        for sign in (-1.0, 1.0):
            normals.append(sign * R[k])
            centres.append(m.centre + sign * half * R[k])
    centres, normals = np.array(centres), np.array(normals)
    facing = (normals * centres).sum(1) < 0  # the faces turned toward the camera (two sides; top and bottom not)
    assert facing.sum() == 2
    np.testing.assert_array_equal(m.observed(centres), facing)
    pts, nrm = m.surface(step_m=0.004)
    assert m.observed(pts)[(nrm * pts).sum(1) < 0].mean() > 0.95


def test_invalid_inputs_raise():
    with pytest.raises(InputError):
        _box(np.zeros(3), np.zeros(3), 0.0, [0.04, 0.04, 0.1])
    with pytest.raises(InputError):
        _box(np.array([0, 0, 1.0]), np.zeros(3), 0.0, [0.04, 0.0, 0.1])
    with pytest.raises(InputError):
        _box(np.array([0, 0, 1.0]), np.zeros(3), 0.0, [0.04, 0.1])


def test_interface_is_the_common_one():
    m = _box(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.05, 0.5]), 10.0, [0.05, 0.05, 0.10])
    assert isinstance(m, ObjectModel) and isinstance(standing(m.axis, m.foot, [0, 0.1], [0.02, 0.02]), ObjectModel)
    g = m.to_geometry()
    np.testing.assert_allclose(g.centroid, m.foot + 0.05 * m.axis)
    assert g.axis_method == "model" and g.radius == pytest.approx(0.025) and g.height == pytest.approx(0.10)
    d = m.to_dict()
    assert d["model"] == "box" and d["width_m"] == pytest.approx(0.05)
    s = m.scaled_about_camera(1.1)
    np.testing.assert_allclose(s.foot, m.foot * 1.1)
    assert s.height_m == pytest.approx(0.11)
    box = m.project_bbox(K)
    assert box is not None
    depth, _ = m.render(K)
    rows, cols = np.nonzero(depth > 0)
    assert box[0] <= cols.min() and cols.max() < box[2] and box[1] <= rows.min() and rows.max() < box[3]


# ------------------------------------------------------------------ fitting from one view
CASES = [  # (pitch deg, yaw deg, width, length, height): the square bottle turned, face-on, and a non-square box
    (45.0, 20.0, 0.060, 0.060, 0.120),
    (35.0, 0.0, 0.060, 0.060, 0.120),
    (50.0, 37.0, 0.050, 0.070, 0.100),
]


@pytest.mark.parametrize(("pitch", "yaw", "w", "length", "h"), CASES)
def test_square_bottle_gets_a_box_model(pitch, yaw, w, length, h):
    up, plane, centre = bench_view(pitch, 0.40)
    side = np.cross(up, [0, 0, 1.0])
    true = _box(up, centre + 0.03 * side / np.linalg.norm(side), yaw, [w, length, h])
    depth, _ = true.render(K_D435)
    # glass: only every fifth return on the bottle survives, the rest are missing
    rng = np.random.default_rng(1)
    raw = np.where(rng.random(depth.shape) < 0.2, depth, 0.0).astype(np.float32)
    model = fit_object_model(depth > 0, K_D435, plane, depth_m=raw)
    assert isinstance(model, BoxModel), model
    assert _yaw_error_deg(model, true) < 5.0
    np.testing.assert_allclose(_sides(model, true), [w, length], atol=0.003)
    assert model.height_m == pytest.approx(h, abs=0.003)
    assert np.linalg.norm(model.foot - true.foot) < 0.004
    assert model.iou > 0.97 and model.quality == "good"
    assert model.square == (yaw == 0.0)


def test_cylinder_still_gets_a_solid_of_revolution():
    up, plane, centre = bench_view(45.0, 0.40)
    true = standing(up, centre, [0.0, 0.12], [0.03, 0.03])
    depth, _ = true.render(K_D435)
    model = fit_object_model(depth > 0, K_D435, plane, depth_m=depth)
    assert isinstance(model, RevolutionModel) and model.pose == "standing"


def test_fallback_off_keeps_the_solid_of_revolution():
    up, plane, centre = bench_view(45.0, 0.40)
    true = _box(up, centre, 20.0, [0.06, 0.06, 0.12])
    depth, _ = true.render(K_D435)
    model = fit_object_model(depth > 0, K_D435, plane, cfg=ShapeConfig(fallback="off"))
    assert not isinstance(model, BoxModel)


def test_thin_bar_high_in_the_image_gets_no_model_with_a_reason():
    _, plane, _ = bench_view(40.0, 0.45)
    bar = np.zeros((K_D435.height, K_D435.width), bool)
    bar[20:26, 200:1000] = True
    model = fit_object_model(bar, K_D435, plane)
    assert isinstance(model, NoModel) and model.reason
    box = fit_standing_box(bar, K_D435, plane)
    assert isinstance(box, NoModel) and box.reason


def test_box_search_gives_up_early_on_what_it_cannot_win():
    up, plane, centre = bench_view(50.0, 0.40)
    depth, _ = standing(up, centre, [0.0, 0.12], [0.028, 0.028]).render(K_D435)
    # unconstrained, the best box explains the cylinder's mask to about 0.87; asked to beat 0.99 it stops early
    free = fit_standing_box(depth > 0, K_D435, plane)
    assert isinstance(free, BoxModel) and free.iou < 0.95
    capped = fit_standing_box(depth > 0, K_D435, plane, target_iou=0.99)
    assert isinstance(capped, NoModel) and capped.code == "poor_fit" and "99%" in capped.reason


@pytest.mark.parametrize("size", [(0.06, 0.09, 0.12), (0.06, 0.04, 0.10)])
def test_face_on_box_hidden_side_from_the_top_face_returns(size):
    # one face seen: without depth the footprint is taken square (the limit); returns on the top face fix its height,
    # and the silhouette's far top edge then the hidden side
    up, plane, centre = bench_view(40.0, 0.40)
    true = _box(up, centre, 0.0, size)
    depth, _ = true.render(K_D435)
    assumed = fit_standing_box(depth > 0, K_D435, plane)
    assert isinstance(assumed, BoxModel) and assumed.square
    raw = np.where(np.random.default_rng(2).random(depth.shape) < 0.2, depth, 0.0).astype(np.float32)
    model = fit_standing_box(depth > 0, K_D435, plane, depth_m=raw)
    assert isinstance(model, BoxModel) and not model.square
    np.testing.assert_allclose(_sides(model, true), size[:2], atol=0.003)
    assert model.height_m == pytest.approx(size[2], abs=0.003)
    assert any("top face" in n for n in model.notes)


def test_box_min_iou_threshold_either_side():
    # a clean square bottle: the box explains it to ~0.99; required just below that it is kept, just above it is not
    up, plane, centre = bench_view(45.0, 0.40)
    true = _box(up, centre, 20.0, [0.06, 0.06, 0.12])
    depth, _ = true.render(K_D435)
    model = fit_object_model(depth > 0, K_D435, plane, depth_m=depth)
    assert isinstance(model, BoxModel)
    kept = fit_object_model(depth > 0, K_D435, plane, depth_m=depth, cfg=ShapeConfig(box_min_iou=model.iou - 0.01))
    assert isinstance(kept, BoxModel)
    dropped = fit_object_model(depth > 0, K_D435, plane, depth_m=depth, cfg=ShapeConfig(box_min_iou=model.iou + 0.005))
    assert not isinstance(dropped, BoxModel)
