"""``trials --masks network``: the twin's trial grasps what the user's default pipeline (detector, consistency stage)
found, and a target the detector misses is a perception failure that says so."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.datasets import instances_from_masks
from transgrasp.pipeline import Pipeline
from transgrasp.trials import grasping
from transgrasp.trials.config import CampaignConfig
from transgrasp.trials.scenes import generate_scene

W, H = 320, 240


@pytest.fixture(scope="module")
def scene():
    sample, scene = generate_scene(3, "single", W, H, render_rgb=False)  # flat RGB: the detector is stubbed
    target = next(o.object_id for o in scene.objects if o.transparent
                  and (np.asarray(sample.instance_ids) == o.object_id).any())
    return sample, scene, target


class _Detector:
    """Stands in for the shipped detector: returns the masks it was given."""

    def __init__(self, masks: np.ndarray):
        self.masks = masks

    def __call__(self, rgb):
        return instances_from_masks(self.masks)


def _with_detector(monkeypatch, masks: np.ndarray) -> None:
    grasping._NETWORK_PIPELINES.clear()
    real = Pipeline.from_pretrained.__func__

    def from_pretrained(cls, det_weights=None, depth_weights=None, config=None, device="cpu"):
        pipe = real(cls, det_weights, depth_weights, config, device)
        pipe.segmenter = _Detector(masks)
        return pipe

    monkeypatch.setattr(Pipeline, "from_pretrained", classmethod(from_pretrained))


def test_a_found_target_gets_the_pipelines_candidates(scene, monkeypatch):
    sample, sc, target = scene
    true = np.asarray(sample.instance_ids) == target
    _with_detector(monkeypatch, true[None])
    cfg = CampaignConfig(width=W, height=H, masks="network", n_seeds=128)
    scored, reason = grasping.prepare_candidates(sample, sc, "raw", target, cfg, seed=0)
    assert reason == "" and scored is not None and len(scored) > 0
    assert (scored.grasps.object_ids == target).all()


def test_a_target_the_detector_misses_fails_at_perception_with_the_overlap(scene, monkeypatch):
    sample, sc, target = scene
    true = np.asarray(sample.instance_ids) == target
    rows = np.flatnonzero(true.any(axis=1))
    shifted = np.roll(true, rows[-1] - rows[0] + 5, axis=0)  # the same outline, entirely below the vessel
    assert not (shifted & true).any()
    # and no returns on it: the consistency stage cannot recover it from the raw depth either
    sample = replace(sample, depth_raw_m=np.where(true, 0.0, sample.depth_raw_m).astype(np.float32))
    _with_detector(monkeypatch, shifted[None])
    cfg = CampaignConfig(width=W, height=H, masks="network", n_seeds=128)
    scored, reason = grasping.prepare_candidates(sample, sc, "raw", target, cfg, seed=0)
    assert scored is None
    assert f"did not find object {target}" in reason and "need 0.5" in reason
    assert not reason.startswith("grasp:")  # the campaign books it as a perception failure


def test_network_masks_refuse_the_completion_depth(scene):
    sample, sc, target = scene
    with pytest.raises(InputError, match="--depth raw or gt"):
        grasping.prepare_candidates(sample, sc, "completed", target, CampaignConfig(masks="network"), seed=0)


def test_network_masks_and_render_rgb_path_trace_the_scene():
    assert not CampaignConfig().renders_rgb("raw")
    assert CampaignConfig(masks="network").renders_rgb("raw")
    assert CampaignConfig(render_rgb=True).renders_rgb("gt")
    assert CampaignConfig().renders_rgb("completed")
