"""fit_object_model prepares the mask once for every model it tries: the same models, notes and reasons as the
single fits; and the profile bridging (windowed maxima) against its definition computed sample by sample."""

from __future__ import annotations

import numpy as np
import pytest
from test_shape_revolution import K, bench_view, standing

from transgrasp.shape import NoModel, RevolutionModel, ShapeConfig, fit_object_model, fit_standing_revolution
from transgrasp.shape.fit import bridge_dips


def _bridge_by_definition(r: np.ndarray, n: int, comparable: float) -> np.ndarray:
    out = r.astype(float).copy()
    if n < 1 or len(r) < 3:
        return out
    for i in range(len(r)):
        below = max([0.0, *r[max(i - n, 0):i]])
        above = max([0.0, *r[i + 1:i + 1 + n]])
        lo, hi = min(below, above), max(below, above)
        if lo >= comparable * hi:
            out[i] = max(r[i], lo)
    return out


@pytest.mark.parametrize("seed", range(3))
def test_bridge_dips_matches_its_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(200):
        r = rng.random(int(rng.integers(1, 60))) * (rng.random() < 0.9)
        r[rng.random(len(r)) < 0.3] = 0.0  # gaps
        n, c = int(rng.integers(0, 70)), float(rng.choice([0.0, 0.5, 0.9]))
        np.testing.assert_array_equal(bridge_dips(r, n, c), _bridge_by_definition(r, n, c))


def test_bridge_dips_hand_made_profile() -> None:
    # a one-sample gap in a body is filled, the top closing to 0 is not (the side above it is lower)
    r = np.array([0.03, 0.03, 0.0, 0.03, 0.03, 0.02, 0.0])
    np.testing.assert_array_equal(bridge_dips(r, 2), [0.03, 0.03, 0.03, 0.03, 0.03, 0.02, 0.0])


def test_object_model_is_the_standing_fit_with_its_notes_once() -> None:
    up, plane, centre = bench_view(40.0, 0.40)
    mask = standing(up, centre, [0.0, 0.1], [0.03, 0.03]).render(K)[0] > 0
    cols = np.flatnonzero(mask.any(axis=0))
    # another object beside the left half of the outline: the fit notes it
    others = np.zeros_like(mask)
    others[:, : (cols[0] + cols[-1]) // 2] = True
    others &= ~mask
    # every other model is tried too (lying, box), none wins
    cfg = ShapeConfig(lying_iou_margin=0.2, box_below_iou=1.01)
    single = fit_standing_revolution(mask, K, plane, occluders=others, cfg=cfg)
    both = fit_object_model(mask, K, plane, occluders=others, cfg=cfg)
    assert isinstance(single, RevolutionModel) and isinstance(both, RevolutionModel)
    assert both.pose == "standing"
    np.testing.assert_array_equal(both.foot, single.foot)
    np.testing.assert_array_equal(both.radii_m, single.radii_m)
    assert both.iou == single.iou
    assert sum("another object or the image border" in n for n in single.notes) == 1
    assert both.notes == single.notes  # not repeated by the other models tried on the same prepared mask


def test_object_model_reasons_when_the_mask_cannot_be_prepared() -> None:
    _, plane, _ = bench_view(40.0, 0.40)
    tiny = np.zeros((K.height, K.width), bool)
    tiny[100:105, 100:105] = True
    res = fit_object_model(tiny, K, plane)
    assert isinstance(res, NoModel) and res.code == "too_small"
    assert res.reason.startswith("standing: the mask has 25 pixels") and "; lying: the mask has 25 pixels" in res.reason
    alone = fit_object_model(tiny, K, plane, cfg=ShapeConfig(try_lying=False))
    assert isinstance(alone, NoModel) and alone.reason == fit_standing_revolution(tiny, K, plane).reason


def test_scale_from_returns_hands_on_the_cast_of_the_model_it_returns() -> None:
    from transgrasp.shape.fit import prepare_silhouette, scale_from_returns

    up, plane, centre = bench_view(40.0, 0.40)
    true = standing(up, centre, [0.0, 0.06, 0.1], [0.03, 0.03, 0.02])
    depth = true.render(K)[0]
    # the model fitted 3% too near: the returns (the true surface) scale it back
    near = true.scaled_about_camera(0.97)
    sil = prepare_silhouette(depth > 0, K, plane, depth, None, ShapeConfig())
    model, n_agree, _, returns = scale_from_returns(near, sil, depth, K, ShapeConfig(agree_m=0.02))
    assert n_agree > 1000 and model.scale == pytest.approx(1.0, abs=1e-3)  # 0.97 x the 1 / 0.97 applied
    np.testing.assert_allclose(model.foot, true.foot, atol=1e-3)
    assert returns is not None and returns[2] is not None
    for got, fresh in zip(returns[2], model.segment_hits(returns[1]), strict=True):
        np.testing.assert_allclose(got, fresh, rtol=1e-12)
        assert np.array_equal(np.isfinite(got), np.isfinite(fresh))
