"""Calibration labels: several candidates of one scene's target executed in the twin, with their score components."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.config import to_dict
from transgrasp.core.interrupt import check_stop
from transgrasp.sim.scenes import twin_scene
from transgrasp.trials.config import CampaignConfig
from transgrasp.trials.grasping import execute_candidate, prepare_candidates
from transgrasp.trials.scenes import generate_scene
from transgrasp.trials.store import RecordStore

__all__ = ["CALIBRATION_COMPONENTS", "label_candidates", "label_scenes"]


def label_candidates(
    seed: int, scenario: str, k: int, depth: str, cfg: CampaignConfig | None = None
) -> list[dict[str, Any]]:
    """Execute up to ``k`` candidates of one scene's target (spread over the raw ranking) → calibration rows."""
    cfg = cfg or CampaignConfig()
    sample, scene = generate_scene(seed, scenario, cfg.width, cfg.height, render_rgb=cfg.renders_rgb(depth))
    bodies, targets = twin_scene(scene, np.asarray(sample.instance_ids))
    if not targets:
        return []
    target = int(targets[int(np.random.default_rng([int(seed), 7]).integers(len(targets)))])
    scored, _ = prepare_candidates(sample, scene, depth, target, cfg, seed, exhaustive=True)
    if scored is None:
        return []
    order = np.argsort(-scored.components["raw"], kind="stable")
    picks = order[np.unique(np.linspace(0, len(order) - 1, num=min(k, len(order))).round().astype(int))]
    rows = []
    for j, i in enumerate(picks):
        comps = scored.record(int(i))["components"]
        values = {c: comps.get(c) for c in CALIBRATION_COMPONENTS}
        if values["q"] is None:
            values["q"] = 0.0  # Q1 not computed (its gates failed first): the calibrator reads it as 0
        if any(v is None for v in values.values()):
            continue  # a component the refiner could not compute: no label for this candidate
        _, out = execute_candidate(bodies, scored, int(i), scene.T_world_cam, target, cfg)
        rows.append(
            {
                "group": f"seed{seed}:obj{target}",
                "candidate": j,
                **values,
                "success": bool(out.success),
                "failed_stage": out.evaluation.failed_stage,
            }
        )
    return rows


CALIBRATION_COMPONENTS = ("raw", "radial", "angle", "centroid", "anti", "q")
"""Score components written to the calibration labels (grasp's ``COMPONENTS``)."""


def label_scenes(
    n_scenes: int,
    first_seed: int,
    scenario: str,
    k: int,
    depth: str,
    cfg: CampaignConfig | None = None,
    *,
    records: str | Path | None = None,
    on_scene: Callable[[bool], None] | None = None,
) -> list[dict[str, Any]]:
    """:func:`label_candidates` on scenes ``first_seed, first_seed + 1, ...`` (``n_scenes`` of them), rows in order.

    ``records``: a folder of finished scenes (:class:`~transgrasp.trials.store.RecordStore`), saved as each is
    done and loaded instead of run on a rerun with the same arguments, so a killed labelling run resumes.
    ``on_scene(loaded)`` is called after each scene (``loaded``: it came from ``records``).
    """
    cfg = cfg or CampaignConfig()
    store = None
    if records is not None:
        settings = {"first_seed": int(first_seed), "scenario": scenario, "candidates": int(k), "depth": depth,
                    "config": to_dict(cfg)}
        store = RecordStore(records, "labels", settings)
    rows: list[dict[str, Any]] = []
    for i in range(n_scenes):
        done = store.load(i) if store is not None else None
        if done is None:
            scene_rows = label_candidates(first_seed + i, scenario, k, depth, cfg)
            check_stop()  # a scene labelled while a stop arrived may be off: not kept
            if store is not None:
                store.save(i, {"rows": scene_rows})
        else:
            scene_rows = done["rows"]
        rows += scene_rows
        if on_scene is not None:
            on_scene(done is not None)
    check_stop()
    return rows
