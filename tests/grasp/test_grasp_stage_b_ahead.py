"""The refiner computes the ranking's next stage-B batches ahead in one call (``refine._STAGE_B_AHEAD``) and writes
each batch's results only when the ranking reaches it. Every output must be that of one batch at a time, bit for
bit: checked on cluttered scenes where the ranking needs several batches and stops short of the end (batches computed
ahead and never reached must leave no trace)."""

from __future__ import annotations

import numpy as np
import pytest
from test_grasp_sweep_lazy import TABLE, _clutter, _front_half, _given

import transgrasp.grasp.refine as refine_mod
from transgrasp.grasp import RefineConfig, score_grasps


def _dump(sg) -> list[bytes]:
    out = [sg.grasps.array.tobytes(), sg.order.tobytes(), sg.contacts.tobytes(), sg.contact_normals.tobytes(),
           "|".join(map(str, sg.q1_reason)).encode()]
    out += [k.encode() + v.tobytes() for k, v in sorted(sg.components.items())]
    out += [k.encode() + v.tobytes() for k, v in sorted(sg.failures.items())]
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stage_b_ahead_changes_nothing(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    cloud, geo = _front_half(seed)
    scene = np.concatenate([cloud.points, _clutter(seed)])
    given = _given(seed)
    configs = ((10, 2), (30, 2), (10, 8), (1, 1))  # (top_k, q1_batch): stage-B batches of 16 and 32
    runs = {}
    for ahead in (1, 2, 8, 1000):
        monkeypatch.setattr(refine_mod, "_STAGE_B_AHEAD", ahead)
        for top_k, q1_batch in configs:
            sg = score_grasps(given, cloud, geo, RefineConfig(top_k=top_k, q1_batch=q1_batch), scene_points=scene,
                              table=TABLE)
            runs[(ahead, top_k, q1_batch)] = (_dump(sg), int(np.isfinite(sg.components["n_between"]).sum()), len(sg))
    # non-trivial: the ranking stopped after several batches, short of the end, in most configurations
    deep = [runs[(1, *c)][1] for c in configs if 48 < runs[(1, *c)][1] < runs[(1, *c)][2] // 2]
    assert len(deep) >= 2 or seed == 1
    for c in configs:
        for ahead in (2, 8, 1000):
            assert runs[(ahead, *c)] == runs[(1, *c)], (ahead, c)
