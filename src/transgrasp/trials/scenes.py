"""The scenes of a campaign: drawn by :mod:`transgrasp.synth`, paired with the twin's bodies of the same scene."""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.errors import InputError, TransGraspError

__all__ = ["SceneRejectedError", "generate_scene"]


def _synth_config() -> Any:
    """Synth defaults, without round-bottom test tubes: they cannot stand on a bench (they live in a rack,
    which the twin does not model), so a pick-and-place that must end upright is meaningless for them."""
    from dataclasses import replace

    from transgrasp.labware import catalogue
    from transgrasp.synth.config import SynthConfig

    cfg = SynthConfig()
    names = tuple(sorted(n for n, spec in catalogue().items() if spec.kind != "test_tube"))
    return replace(cfg, scene=replace(cfg.scene, vessel_names=names))


def generate_scene(seed: int, scenario: str, width: int, height: int, *, render_rgb: bool) -> tuple[Any, Any]:
    """(synth sample with images, BenchScene with bodies) of scene ``seed`` (index 0 of run ``seed``).

    The scene is drawn twice from the same seeded generator — once inside ``generate_sample`` for the
    images, once by ``sample_scene`` for the bodies — and the two are checked to agree.
    """
    from transgrasp.synth.camera import d435_intrinsics
    from transgrasp.synth.generate import generate_sample, sample_rng
    from transgrasp.synth.scene import sample_scene

    cfg = _synth_config()
    sample = generate_sample(
        cfg, seed=int(seed), index=0, scenario=scenario, width=width, height=height, render_rgb=render_rgb
    )
    scene = sample_scene(sample_rng(int(seed), 0), cfg.scene, scenario, d435_intrinsics(width, height))
    meta_poses = {int(o["id"]): np.asarray(o["T_world_obj"]) for o in sample.meta["objects"]}
    for obj in scene.objects:
        M = meta_poses.get(int(obj.object_id))
        if M is None or not np.allclose(M, obj.T_world_obj.matrix, atol=1e-9):
            raise InputError(
                f"scene {seed}: the synth generator is not deterministic (object {obj.object_id} differs); "
                "cannot pair its images with the twin's bodies"
            )
    return sample, scene


class SceneRejectedError(TransGraspError):
    """The scene has no vessel a pick-and-place trial can start from (none stable, upright and visible)."""
