"""The top of a standing model: cut at the rim (the visual hull's cone above it projects inside the rim), open
or closed as the returns say, and left alone when the top is hidden."""

from __future__ import annotations

import numpy as np
import pytest
from test_shape_revolution import K_D435, bench_view, standing
from test_shape_verify import bench_depth

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.shape import ShapeConfig, fit_object_model

R, H = 0.03, 0.12


@pytest.fixture(scope="module", params=[40.0, 60.0])
def scene(request):
    up, plane, centre = bench_view(request.param, 0.45)
    closed = standing(up, centre, [0.0, H], [R, R])
    return up, plane, closed


def _bench_and(model, plane, returns_inside: bool) -> np.ndarray:
    """The bench everywhere, and inside the model's silhouette its own rendered depth (or nothing)."""
    d, _ = model.render(K_D435)
    bench = bench_depth(plane)
    inside = np.where(returns_inside, d, 0.0)
    return np.where(d > 0, inside, bench).astype(np.float32), d > 0


def test_a_closed_cylinder_seen_from_above_is_cut_at_its_rim(scene):
    # the mask alone (no returns on the glass): the carve rises past the rim as a cone (at 40 deg pitch ~20 mm,
    # the old models' 106-117 mm for Tracebot's 101 mm body); cut at the rim, the model's height is the
    # cylinder's within two height steps
    _, plane, closed = scene
    depth, mask = _bench_and(closed, plane, returns_inside=False)
    model = fit_object_model(mask, K_D435, plane, depth_m=depth, cfg=ShapeConfig())
    assert model.pose == "standing"
    assert abs(model.height_m - H) <= 2 * ShapeConfig().height_step_m + 1e-9, model.height_m
    assert any("flat top" in n for n in model.notes)
    # the cut leaves the silhouette as it was: the model still explains the mask
    assert model.iou >= 0.95


def test_the_returns_choose_an_open_or_a_closed_top(scene):
    up, plane, closed = scene
    opened = standing(up, closed.foot, [0.0, H], [R, R])
    opened = type(opened)(axis=opened.axis, foot=opened.foot, heights_m=opened.heights_m, radii_m=opened.radii_m,
                          open_top=True)
    for truth, want_open in ((closed, False), (opened, True)):
        depth, _ = _bench_and(truth, plane, returns_inside=True)
        mask = closed.render(K_D435)[0] > 0  # (the same silhouette: the rim's ellipse is inside it)
        model = fit_object_model(mask, K_D435, plane, depth_m=depth, cfg=ShapeConfig())
        assert model.open_top == want_open, (want_open, model.notes)
        assert abs(model.height_m - H) <= 2 * ShapeConfig().height_step_m + 1e-9


def test_a_top_cut_by_the_image_border_is_not_cut(scene):
    # the frame's top edge crosses the cylinder's upper third: the mask's top is the border, not the rim, so the
    # model is not cut there (the vessel goes on past the frame); the same frame shifted down shows the rim and is
    # cut (either side of the rule). (A nearer object hiding only the top cannot stand on the bench in front:
    # masks whose lowest row lies above the vessel's stand behind it and do not block its outline.)
    _, plane, closed = scene
    depth, mask = _bench_and(closed, plane, returns_inside=False)
    vv = np.flatnonzero(mask.any(axis=1))
    for cut, want_cut in ((vv[0] + (vv[-1] - vv[0]) // 3, False), (max(vv[0] - 20, 0), True)):
        K = CameraIntrinsics(K_D435.fx, K_D435.fy, K_D435.cx, K_D435.cy - cut, K_D435.width, K_D435.height - cut)
        model = fit_object_model(mask[cut:], K, plane, depth_m=depth[cut:], cfg=ShapeConfig())
        assert any("flat top" in n for n in model.notes) == want_cut, (cut, model.notes)
        assert model.height_m > 0.5 * H


def test_the_blocked_share_of_the_upper_outline_threshold_either_side(scene):
    # the border-cut frame of the test above: its upper outline lies all along the border zone (share ~1), so the cut
    # is refused at the default 0.2 and taken when the threshold allows every share
    _, plane, closed = scene
    depth, mask = _bench_and(closed, plane, returns_inside=False)
    vv = np.flatnonzero(mask.any(axis=1))
    cut = vv[0] + (vv[-1] - vv[0]) // 3
    K = CameraIntrinsics(K_D435.fx, K_D435.fy, K_D435.cx, K_D435.cy - cut, K_D435.width, K_D435.height - cut)
    for limit, want_cut in ((ShapeConfig().rim_max_blocked, False), (1.0, True)):
        model = fit_object_model(mask[cut:], K, plane, depth_m=depth[cut:], cfg=ShapeConfig(rim_max_blocked=limit))
        assert any("flat top" in n for n in model.notes) == want_cut, (limit, model.notes)
