"""Batches of twin trials on freshly generated scenes: the paper's success-rate table.

One trial (:func:`scene_trial`): generate scene ``(seed, index)`` with :mod:`transgrasp.synth`
(settled by the twin), take the depth the trial studies (``gt``: synth's AOV ground truth;
``raw``: synth's D435 sensor model; ``completed``: raw depth completed by
:mod:`transgrasp.depth` on the rendered RGB), back-project the target's pixels (ground-truth
instance mask) into a cloud, sample antipodal candidates (:mod:`transgrasp.grasp`), pick the best
by the strategy (``raw``: the sampler's task-agnostic score, our GraspNet stand-in; ``refined``:
the paper's S_final with safety gates), carry it out in the twin and judge it
(:mod:`transgrasp.trials.grasping`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.config import to_dict
from transgrasp.core.errors import InputError
from transgrasp.core.interrupt import check_stop
from transgrasp.sim.scenes import twin_scene
from transgrasp.sim.trial import TrialOutcome
from transgrasp.trials.config import DEPTHS, SCENARIOS, STRATEGIES, CampaignConfig
from transgrasp.trials.grasping import execute_candidate, failed_outcome, pick_candidate, prepare_candidates
from transgrasp.trials.scenes import SceneRejectedError, generate_scene
from transgrasp.trials.store import RecordStore

__all__ = [
    "SceneTrial",
    "failure_counts",
    "format_table",
    "parse_shard",
    "run_campaign",
    "scene_trial",
    "summarise",
    "trial_seeds",
]


@dataclass
class SceneTrial:
    """One executed trial on a generated scene (or a failure before execution)."""

    scene_seed: int
    object_id: int
    strategy: str
    depth: str
    grasp: dict[str, Any] | None
    outcome: TrialOutcome
    timings_s: dict[str, float]

    def to_record(self) -> dict[str, Any]:
        """``trials.json`` entry (issue schema first, extra diagnostics after)."""
        rec = self.outcome.to_record()
        return {
            "scene_seed": int(self.scene_seed),
            "object_id": int(self.object_id),
            "strategy": self.strategy,
            "grasp": self.grasp,
            "success": rec["success"],
            "failed_stage": rec["failed_stage"],
            "slip_mm": rec["slip_mm"],
            "max_tilt_deg": rec["max_tilt_deg"],
            "spill_margin_m": rec["spill_margin_m"],
            "depth": self.depth,
            "reason": rec["reason"],
            "held_object_id": rec["held_object_id"],
            "stages": rec["stages"],
            "sim_time_s": rec["sim_time_s"],
            "timings_s": {**self.timings_s, "trial_s": rec["wall_time_s"]},
            "mujoco_warnings": rec["mujoco_warnings"],
        }

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> SceneTrial:
        """The trial a :meth:`to_record` dict describes (its outcome without plan, log and robot)."""
        timings = dict(record["timings_s"])
        outcome = TrialOutcome.from_record({**record, "wall_time_s": timings.pop("trial_s")})
        return cls(
            record["scene_seed"], record["object_id"], record["strategy"], record["depth"], record["grasp"], outcome,
            timings,
        )


def scene_trial(
    seed: int,
    scenario: str,
    strategies: tuple[str, ...],
    depth: str,
    cfg: CampaignConfig | None = None,
    *,
    keep_robot: bool = False,
) -> list[SceneTrial]:
    """One scene, one target, one trial per strategy (same candidates, same twin scene).

    Raises:
        SceneRejectedError: nothing in the scene can be a target (see :func:`twin_scene`).
    """
    cfg = cfg or CampaignConfig()
    if scenario not in SCENARIOS:
        raise InputError(f"scenario must be one of {SCENARIOS}, got {scenario!r}")
    if depth not in DEPTHS:
        raise InputError(f"depth must be one of {DEPTHS}, got {depth!r}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    sample, scene = generate_scene(seed, scenario, cfg.width, cfg.height, render_rgb=cfg.renders_rgb(depth))
    bodies, targets = twin_scene(scene, np.asarray(sample.instance_ids))
    timings["scene_s"] = time.perf_counter() - t0
    if not targets:
        raise SceneRejectedError(f"scene {seed}: no stable, upright, visible glass vessel")
    rng = np.random.default_rng([int(seed), 7])
    target = int(targets[int(rng.integers(len(targets)))])
    t0 = time.perf_counter()
    scored, reason = prepare_candidates(sample, scene, depth, target, cfg, seed)
    timings["grasp_s"] = time.perf_counter() - t0
    if scored is None:
        stage, _, why = reason.partition(":") if reason.startswith("grasp:") else ("perception", "", reason)
        out = failed_outcome(stage, why)
        return [SceneTrial(seed, target, s, depth, None, out, timings) for s in strategies]
    results = []
    for strategy in strategies:
        i, why = pick_candidate(scored, strategy)
        if i is None:
            results.append(SceneTrial(seed, target, strategy, depth, None, failed_outcome("grasp", why), timings))
            continue
        rec, out = execute_candidate(bodies, scored, i, scene.T_world_cam, target, cfg, keep_robot=keep_robot)
        results.append(SceneTrial(seed, target, strategy, depth, rec, out, dict(timings)))
    return results


def trial_seeds(k: int, n_trials: int, first_seed: int, max_tries: int) -> list[int]:
    """Scene seeds trial ``k`` of ``n_trials`` tries in order: ``first_seed + k``, then ``+ n_trials`` steps.

    Every trial owns its seeds, so any subset of trials (a shard) draws the same scenes as the whole run.
    """
    return [int(first_seed) + int(k) + r * int(n_trials) for r in range(int(max_tries))]


def parse_shard(text: str | None) -> tuple[int, int]:
    """``"i/N"`` -> (i, N) with 0 <= i < N; None -> (0, 1)."""
    if text is None:
        return 0, 1
    try:
        i_s, n_s = text.split("/")
        i, n = int(i_s), int(n_s)
    except ValueError as exc:
        raise InputError(f"--shard must look like i/N (e.g. 0/4), got {text!r}") from exc
    if n < 1 or not 0 <= i < n:
        raise InputError(f"--shard {text!r}: need N >= 1 and 0 <= i < N")
    return i, n


def run_campaign(
    n_trials: int,
    first_seed: int,
    scenario: str,
    strategies: tuple[str, ...],
    depth: str,
    cfg: CampaignConfig | None = None,
    *,
    shard: tuple[int, int] = (0, 1),
    on_trial: Callable[[bool], None] | None = None,
    keep_first_robot: bool = False,
    records: str | Path | None = None,
) -> tuple[list[SceneTrial], list[tuple[int, str]]]:
    """Trials ``k = i, i + N, ...`` (shard ``(i, N)``) of ``n_trials``; trial ``k`` tries the seeds of
    :func:`trial_seeds` until a scene has a vessel to pick (rejected scenes are listed, ``max_scene_tries`` each).

    Shards' outputs concatenate to the unsharded run's.

    Args:
        on_trial: called after each trial with ``True`` when it was loaded from ``records``.
        records: a folder of finished trials (:class:`~transgrasp.trials.store.RecordStore`): each trial is
            saved there when done, and one found there (made with the same arguments and config) is loaded
            instead of run, so a killed campaign resumes. With ``keep_first_robot`` the first trial is run
            again (a loaded trial has no robot to render).

    Returns:
        (trials, rejected (seed, reason) pairs).
    """
    cfg = cfg or CampaignConfig()
    i_shard, n_shards = shard
    store = None
    if records is not None:
        settings = {"n_trials": int(n_trials), "first_seed": int(first_seed), "scenario": scenario,
                    "strategies": list(strategies), "depth": depth, "config": to_dict(cfg)}
        store = RecordStore(records, "trial", settings)
    trials: list[SceneTrial] = []
    rejected: list[tuple[int, str]] = []
    for k in range(i_shard, n_trials, n_shards):
        keep_robot = keep_first_robot and k == i_shard
        done = store.load(k) if store is not None and not keep_robot else None
        if done is not None:
            trials += [SceneTrial.from_record(r) for r in done["trials"]]
            rejected += [(int(seed), str(why)) for seed, why in done["rejected"]]
        else:
            trials_k, rejected_k = _one_trial(k, n_trials, first_seed, scenario, strategies, depth, cfg, keep_robot)
            check_stop()  # a trial run while a stop arrived may be off: not kept (see transgrasp.core.interrupt)
            if store is not None:
                store.save(k, {"trials": [t.to_record() for t in trials_k], "rejected": rejected_k})
            trials += trials_k
            rejected += rejected_k
        if on_trial is not None:
            on_trial(done is not None)
    check_stop()
    return trials, rejected


def _one_trial(
    k: int,
    n_trials: int,
    first_seed: int,
    scenario: str,
    strategies: tuple[str, ...],
    depth: str,
    cfg: CampaignConfig,
    keep_robot: bool,
) -> tuple[list[SceneTrial], list[tuple[int, str]]]:
    """Trial ``k``: its scene seeds in turn until one has a vessel to pick; (trials, rejected (seed, reason))."""
    rejected: list[tuple[int, str]] = []
    seeds = trial_seeds(k, n_trials, first_seed, cfg.max_scene_tries)
    for seed in seeds:
        try:
            return scene_trial(seed, scenario, strategies, depth, cfg, keep_robot=keep_robot), rejected
        except SceneRejectedError as exc:
            rejected.append((seed, str(exc)))
    raise SceneRejectedError(f"trial {k}: none of the scenes {seeds} has a vessel to pick")


def summarise(trials: list[SceneTrial]) -> dict[str, dict[str, Any]]:
    """``{strategy: {"attempts", "successes", "rate"}}`` (rate in [0, 1])."""
    out: dict[str, dict[str, Any]] = {}
    for t in trials:
        s = out.setdefault(t.strategy, {"attempts": 0, "successes": 0, "rate": 0.0})
        s["attempts"] += 1
        s["successes"] += int(t.outcome.success)
    for s in out.values():
        s["rate"] = s["successes"] / s["attempts"] if s["attempts"] else 0.0
    return out


def failure_counts(trials: list[SceneTrial]) -> dict[str, dict[str, int]]:
    """``{strategy: {failed_stage: count}}``."""
    out: dict[str, dict[str, int]] = {}
    for t in trials:
        st = t.outcome.evaluation.failed_stage
        if st is not None:
            d = out.setdefault(t.strategy, {})
            d[st] = d.get(st, 0) + 1
    return out


def format_table(scenario: str, summary: dict[str, dict[str, Any]]) -> list[list[str]]:
    """Rows of the paper-style table: scenario, then attempts / successes / rate for each strategy."""
    row = [scenario]
    for strategy in STRATEGIES:
        if strategy in summary:
            s = summary[strategy]
            row += [str(s["attempts"]), str(s["successes"]), f"{100 * s['rate']:.1f}"]
    return [row]
