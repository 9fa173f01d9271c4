"""The sampler tests collisions ``sampler._COLLISION_BATCH`` candidates at a time, in raw-score order, until
``max_candidates`` are free: the candidates it returns must not depend on that batch size (bit for bit), also when
it stops early (``max_candidates`` reached in the first batches) and when the scene's clutter blocks many."""

from __future__ import annotations

import numpy as np
import pytest

import transgrasp.grasp.sampler as sampler_mod
from transgrasp.grasp import SamplerConfig, sample_antipodal_grasps
from transgrasp.grasp.analytic import cylinder_scene


@pytest.mark.parametrize("max_candidates", [7, 100, 1000])
def test_candidates_do_not_depend_on_the_collision_batch(max_candidates: int, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = cylinder_scene(noise_m=0.0005, n_theta=40, n_axial=32, seed=4)
    rng = np.random.default_rng(4)
    clutter = sc.centre + rng.normal(0.0, 0.06, (600, 3))  # blocks part of the approaches
    scene = np.concatenate([sc.scene_points, clutter])
    cfg = SamplerConfig(n_seeds=256, n_approaches=12, seed=0, max_candidates=max_candidates)
    out = {}
    for batch in (1, 5, 256, 1024, 10**6):
        monkeypatch.setattr(sampler_mod, "_COLLISION_BATCH", batch)
        out[batch] = sample_antipodal_grasps(sc.cloud, cfg, scene_points=scene, table=sc.table).array
    ref = out[256]
    assert 0 < len(ref) <= max_candidates
    for batch, arr in out.items():
        assert arr.tobytes() == ref.tobytes(), batch
