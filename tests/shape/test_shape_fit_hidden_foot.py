"""A standing vessel whose foot is hidden behind a nearer object: the returns in front of the model bound its distance.

The scene: a cylinder behind a wider, lower one that hides its foot. Without depth the silhouette puts the foot where
the lowest visible outline's rays meet the bench — too far back; the sensor's returns on glass lie on or behind the
surface, so a model with many returns in front of it is too far and is brought toward the camera.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_shape_revolution import K, bench_view, standing

from transgrasp.shape import RevolutionModel, ShapeConfig, fit_object_model, fit_standing_revolution


def _scene(pitch_deg: float, seed: int = 0, share_on: float = 0.15):
    """A 20 mm cylinder 120 mm tall, its foot hidden by a 45 mm, 60 mm tall one 90 mm nearer; raw depth with
    ``share_on`` of the returns on the surface (±0.5 mm), 45% seen through (2-6 cm behind), the rest missing."""
    up, plane, centre = bench_view(pitch_deg, 0.40)
    toward = -(centre - (centre @ up) * up)
    toward /= np.linalg.norm(toward)
    back = standing(up, centre, [0.0, 0.12], [0.02, 0.02])
    front = standing(up, centre + 0.09 * toward, [0.0, 0.06], [0.045, 0.045])
    d_back, d_front = back.render(K)[0], front.render(K)[0]
    front_mask = d_front > 0
    back_mask = (d_back > 0) & ~(front_mask & ((d_front < d_back) | (d_back == 0)))
    rng = np.random.default_rng(seed)
    raw = np.zeros_like(d_back)
    v, u = np.nonzero(back_mask)
    kind = rng.random(len(v))
    on = kind < share_on
    behind = (kind >= share_on) & (kind < share_on + 0.45)
    raw[v[on], u[on]] = d_back[v[on], u[on]] + rng.normal(0, 5e-4, on.sum())
    raw[v[behind], u[behind]] = d_back[v[behind], u[behind]] + rng.uniform(0.02, 0.06, behind.sum())
    return plane, centre, back_mask, front_mask, raw, (d_back > 0).sum() - back_mask.sum()


@pytest.mark.parametrize("pitch", [30.0, 45.0])
def test_hidden_foot_is_brought_to_where_the_returns_allow(pitch: float) -> None:
    plane, centre, mask, occ, raw, n_hidden = _scene(pitch)
    assert n_hidden > 800  # the foot really is hidden
    # the silhouette alone: too far back (42 / 101 mm at these views), still a 'good' silhouette fit
    blind = fit_standing_revolution(mask, K, plane, occluders=occ)
    assert isinstance(blind, RevolutionModel)
    assert np.linalg.norm(blind.foot - centre) > 0.03
    assert any("foot is hidden" in n for n in blind.notes)
    assert blind.iou > 0.9 and blind.quality == "poor"  # its distance is unchecked, however well it fits the mask
    # with the raw depth: on the bench within 3 mm of the true foot, the right width, the whole height
    fit = fit_standing_revolution(mask, K, plane, occluders=occ, depth_m=raw)
    assert isinstance(fit, RevolutionModel)
    assert np.linalg.norm(fit.foot - centre) < 3e-3
    assert abs(float(fit.foot @ plane.normal) + plane.offset_m) < 1e-6  # the foot stands on the bench
    assert abs(fit.radius_at(0.09) - 0.02) < 1.5e-3
    assert fit.height_m > 0.115  # extended down to the bench behind the occluder
    assert fit.scale < 0.95
    assert fit.quality == "good"
    # the same through the user's entry point
    best = fit_object_model(mask, K, plane, occluders=occ, depth_m=raw)
    assert isinstance(best, RevolutionModel) and best.pose == "standing"
    assert np.linalg.norm(best.foot - centre) < 3e-3


def test_hidden_foot_without_returns_in_front_stays() -> None:
    # returns only far behind (seen through): nothing says the model is too far, so it is not moved
    plane, _centre, mask, occ, raw, _ = _scene(45.0, share_on=0.0)
    raw = np.where(raw > 0, raw + 0.15, 0.0).astype(np.float32)
    blind = fit_standing_revolution(mask, K, plane, occluders=occ)
    fit = fit_standing_revolution(mask, K, plane, occluders=occ, depth_m=raw)
    assert isinstance(blind, RevolutionModel) and isinstance(fit, RevolutionModel)
    np.testing.assert_allclose(fit.foot, blind.foot, atol=1e-9)
    assert fit.quality == "good"  # the returns checked it: none in front


def test_hidden_foot_is_not_brought_nearer_than_the_occluder_hides() -> None:
    # returns pretending the vessel is 40% nearer: the model may come only as near as its extension down to the
    # bench stays behind the occluder (nearer, the extension would show below the occluder's top)
    plane, centre, mask, occ, raw, _ = _scene(45.0)
    fake = np.where(raw > 0, 0.6 * raw, 0.0).astype(np.float32)
    fit = fit_standing_revolution(mask, K, plane, occluders=occ, depth_m=fake)
    assert isinstance(fit, RevolutionModel)
    dist = np.linalg.norm(fit.foot)
    assert dist > 0.75 * np.linalg.norm(centre)
    assert fit.scale > ShapeConfig().hidden_foot_min_scale
    assert fit.quality == "poor"  # the returns still lie in front of it


def test_visible_foot_is_not_moved_by_returns_in_front() -> None:
    # an unoccluded cylinder: the bench fixes it; returns in front of it (a sensor artefact) move it by at most the
    # usual bound, not by the hidden-foot search
    up, plane, centre = bench_view(45.0, 0.40)
    true = standing(up, centre, [0.0, 0.12], [0.02, 0.02])
    d = true.render(K)[0]
    mask = d > 0
    raw = np.where(mask, 0.8 * d, 0.0).astype(np.float32)
    fit = fit_standing_revolution(mask, K, plane, depth_m=raw)
    assert isinstance(fit, RevolutionModel)
    assert not any("foot is hidden" in n for n in fit.notes)
    assert np.linalg.norm(fit.foot - centre) < 0.05 * np.linalg.norm(centre)


def test_a_model_nothing_places_writes_no_depth_and_gets_no_grasp() -> None:
    """Foot hidden and no return on the glass: the model stands where the lowest visible outline puts it, tens of mm
    too far, and says it is not placed; the pipeline then fills its mask from the fallback, not from the model (the
    nearer vessel, whose foot the bench places, still writes its depth)."""
    from test_shape_verify import bench_depth

    from transgrasp.core.frame import RGBDFrame
    from transgrasp.datasets import instances_from_masks
    from transgrasp.pipeline import Pipeline, PipelineConfig

    plane, centre, mask, occ, _, _ = _scene(40.0)
    blind = fit_standing_revolution(mask, K, plane, occluders=occ, depth_m=np.zeros(mask.shape, np.float32))
    assert isinstance(blind, RevolutionModel) and not blind.placed and blind.quality == "poor"
    assert np.linalg.norm(blind.foot - centre) > 0.03
    placed = fit_standing_revolution(occ, K, plane, occluders=mask, depth_m=np.zeros(mask.shape, np.float32))
    assert isinstance(placed, RevolutionModel) and placed.placed
    raw = np.where(mask | occ, 0.0, bench_depth(plane, K)).astype(np.float32)  # glass that loses every return
    frame = RGBDFrame(np.full((K.height, K.width, 3), 128, np.uint8), raw, K)
    res = Pipeline(PipelineConfig(segmentation="given", plan=False))(frame, instances=instances_from_masks(
        np.stack([mask, occ])), table=plane)
    back, front = res.objects
    assert isinstance(back.model, RevolutionModel) and not back.model.placed
    assert isinstance(front.model, RevolutionModel) and front.model.placed
    src = res.depth_source_map
    assert (src[occ] == 2).mean() > 0.99  # the placed model's depth
    assert not (src[mask] == 2).any()  # none from the unplaced one: the fallback's (3) or missing (0)
    assert (src[mask] == 3).mean() > 0.9
    assert any("distance is unchecked" in n for n in res.notes)
    # and no grasp is offered on it: located and reported, skipped with the reason (unless the caller opts out)
    assert back.scored is None and back.chosen is None and "distance is unchecked" in (back.skipped or "")
    assert front.skipped is None and front.scored is not None
    loose = Pipeline(PipelineConfig(segmentation="given", plan=False, refuse_unplaced=False))(
        frame, instances=instances_from_masks(np.stack([mask, occ])), table=plane)
    assert loose.objects[0].skipped is None and loose.objects[0].scored is not None
