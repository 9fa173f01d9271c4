"""Another object's mask next to the outline hides the vessel only if that object can stand in front of it.

A vessel standing behind the one fitted shows above it in the image (its foot is higher up: farther along the
bench); the outline next to it is the fitted vessel's own, and must carve — else its top grows into the other mask.
"""

from __future__ import annotations

import numpy as np
from test_shape_revolution import K, bench_view, standing

from transgrasp.shape import RevolutionModel, ShapeConfig, fit_standing_revolution
from transgrasp.shape.fit import _nearer_occluders


def _pair(pitch_deg: float):
    up, plane, centre = bench_view(pitch_deg, 0.40)
    away = centre - (centre @ up) * up
    away /= np.linalg.norm(away)
    front = standing(up, centre, [0.0, 0.08], [0.03, 0.03])
    back = standing(up, centre + 0.10 * away, [0.0, 0.20], [0.03, 0.03])  # taller: peeks out above the front one
    d_front, d_back = front.render(K)[0], back.render(K)[0]
    front_mask = d_front > 0
    back_mask = (d_back > 0) & ~front_mask
    return plane, centre, front_mask, back_mask


def test_a_vessel_behind_does_not_stop_the_top_from_carving() -> None:
    for pitch in (30.0, 45.0):
        plane, centre, front_mask, back_mask = _pair(pitch)
        # the back vessel's mask touches the front one's top outline
        touching = front_mask[1:, :] & back_mask[:-1, :]
        assert touching.sum() > 20
        alone = fit_standing_revolution(front_mask, K, plane)
        fit = fit_standing_revolution(front_mask, K, plane, occluders=back_mask)
        assert isinstance(alone, RevolutionModel) and isinstance(fit, RevolutionModel)
        # the same model as with no other object at all (before: 8 mm taller at 30°, its top grown into the other)
        assert abs(fit.height_m - alone.height_m) < 2e-3
        assert abs(fit.radius_at(0.04) - 0.03) < 1.5e-3
        assert np.linalg.norm(fit.foot - centre) < 3e-3


def test_only_the_objects_behind_are_dropped_from_the_occluders() -> None:
    plane, _centre, front_mask, back_mask = _pair(30.0)
    cfg = ShapeConfig()
    up = np.asarray(plane.normal)

    def nearer(mask: np.ndarray, occ: np.ndarray) -> np.ndarray:
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        return _nearer_occluders(occ, rows, cols, K, up, cfg)

    # fitting the front vessel: the back one stands behind it (its lowest row is higher up) and is dropped
    assert not nearer(front_mask, back_mask).any()
    # fitting the back vessel: the front one reaches lower in the image and stays an occluder
    np.testing.assert_array_equal(nearer(back_mask, front_mask), front_mask)
    fit = fit_standing_revolution(back_mask, K, plane, occluders=front_mask)
    assert isinstance(fit, RevolutionModel) and any("foot is hidden" in n for n in fit.notes)
    # seen with the camera rolled a quarter turn (the bench's up along the image rows) nothing is dropped
    rolled = np.array([up[1], -up[0], up[2]])
    rows, cols = np.flatnonzero(front_mask.any(axis=1)), np.flatnonzero(front_mask.any(axis=0))
    np.testing.assert_array_equal(_nearer_occluders(back_mask, rows, cols, K, rolled, cfg), back_mask)


def test_behind_free_off_keeps_every_other_mask_blocking() -> None:
    # the consistency stage's setting for the detector's masks (a touching detection above may be a piece of the
    # same vessel): the mask above blocks the outline again, so the top is not carved against it
    plane, _centre, front_mask, back_mask = _pair(30.0)
    on = fit_standing_revolution(front_mask, K, plane, occluders=back_mask)
    off = fit_standing_revolution(front_mask, K, plane, occluders=back_mask, cfg=ShapeConfig(behind_free=False))
    assert isinstance(on, RevolutionModel) and isinstance(off, RevolutionModel)
    assert off.height_m > on.height_m + 4e-3  # (8 mm taller at 30°: its top grown into the other mask)


def test_the_pipeline_stage_fits_the_detectors_masks_with_behind_free_off(monkeypatch) -> None:
    from test_shape_verify import bench_depth

    import transgrasp.pipeline as pipeline_module
    from transgrasp.core.frame import RGBDFrame
    from transgrasp.datasets import instances_from_masks
    from transgrasp.pipeline import Pipeline, PipelineConfig
    from transgrasp.shape.verify import VerifyConfig

    plane, _centre, front_mask, back_mask = _pair(30.0)
    seen: list[bool] = []
    real_fit = pipeline_module.fit_object_model

    def spy(*a, **kw):
        seen.append(kw["cfg"].behind_free)
        return real_fit(*a, **kw)

    monkeypatch.setattr(pipeline_module, "fit_object_model", spy)

    masks = np.stack([front_mask, back_mask])
    # glass that loses its returns (a bare bench under the masks would be dropped by the pre-check, unfitted)
    depth = np.where(masks.any(axis=0), 0.0, bench_depth(plane, K)).astype(np.float32)
    frame = RGBDFrame(np.zeros((K.height, K.width, 3), np.uint8), depth, K)
    for mode, want in (("on", False), ("off", True)):
        seen.clear()
        pipe = Pipeline(PipelineConfig(segmentation="given", plan=False, verify=VerifyConfig(mode=mode, recover=False)))
        pipe(frame, instances=instances_from_masks(masks), table=plane)
        assert seen and set(seen) == {want}, (mode, seen)
