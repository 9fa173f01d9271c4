"""Batches of twin trials on freshly generated scenes: the paper's success-rate table and the liquid test.

One trial (:func:`scene_trial`): generate scene ``(seed, index)`` with :mod:`transgrasp.synth`
(settled by the twin), take the depth the trial studies (``gt``: synth's AOV ground truth;
``raw``: synth's D435 sensor model; ``completed``: raw depth completed by
:mod:`transgrasp.depth` on the rendered RGB), back-project the target's pixels (ground-truth
instance mask) into a cloud, sample antipodal candidates (:mod:`transgrasp.grasp`), pick the best
by the strategy (``raw``: the sampler's task-agnostic score, our GraspNet stand-in; ``refined``:
the paper's S_final with safety gates), carry it out in the twin and judge it.

Convention
----------
World = base = synth world (table top z = 0). Grasps come out in the camera frame and are moved
to the world with the scene's ``T_world_cam``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from transgrasp.core.errors import InputError, TransGraspError
from transgrasp.core.transform import RigidTransform
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.criteria import StageResult, TrialEvaluation
from transgrasp.sim.scenes import bodies_from_scene
from transgrasp.sim.trial import TrialConfig, TrialOutcome, run_trial

__all__ = [
    "DEPTHS",
    "SCENARIOS",
    "STRATEGIES",
    "CampaignConfig",
    "LiquidTrial",
    "SceneRejectedError",
    "SceneTrial",
    "format_table",
    "grasp_record",
    "label_candidates",
    "liquid_trial",
    "parse_shard",
    "run_campaign",
    "scene_trial",
    "summarise",
    "trial_seeds",
    "twin_scene",
]

STRATEGIES = ("raw", "refined")
DEPTHS = ("gt", "raw", "completed")
SCENARIOS = ("single", "clutter")


@dataclass
class CampaignConfig:
    trial: TrialConfig = field(default_factory=TrialConfig)
    """Twin, planner and success criteria."""
    width: int = 640
    """Depth image width (px); D435-like intrinsics are scaled to it."""
    height: int = 480
    """Depth image height (px)."""
    min_cloud_points: int = 50
    """Fewer valid depth points on the target than this is a perception failure."""
    max_scene_points: int = 20000
    """Scene points kept (random subset) for gripper collision checks."""
    n_seeds: int = 512
    """Antipodal sampler seeds per object (grasp's default)."""
    max_scene_tries: int = 5
    """Seeds tried per requested trial when a scene has no stable upright vessel to pick (scene rejected)."""
    completion_weights: str | None = None
    """Depth-completion weights for ``--depth completed`` (None = the shipped model)."""
    object_model: Literal["revolution", "off"] = "revolution"
    """The pipeline's one-view object models: 'revolution' (its default) or 'off' (the per-pixel cloud only)."""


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


def _failed_outcome(stage: str, reason: str) -> TrialOutcome:
    ev = TrialEvaluation([StageResult(stage, False, reason)], float("nan"), float("nan"), None, None)
    return TrialOutcome(ev, None, None, 0.0, 0.0, {})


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


def twin_scene(
    scene: Any,
    instance_ids: np.ndarray,
    *,
    min_pixels: int = 200,
    settle_s: float = 1.0,
    max_move_m: float = 0.002,
    max_turn_deg: float = 2.0,
    max_tilt_deg: float = 10.0,
) -> tuple[list[SimBody], list[int]]:
    """Twin bodies of a synth scene, re-settled in the twin, and the ids a trial may target.

    A target is a glass vessel with ≥ ``min_pixels`` visible pixels that stands upright (axis within
    ``max_tilt_deg`` of vertical) and stays put (≤ ``max_move_m``, ≤ ``max_turn_deg``) while the twin
    settles the scene again — a body that moves was not at rest in the twin and would not match the images.
    """
    from transgrasp.sim.settle import settle

    bodies = bodies_from_scene(scene)
    res = settle(bodies, seconds=settle_s, lift_to_table=False)
    targets = []
    for obj, body, T in zip(scene.objects, bodies, res.poses, strict=True):
        moved = float(np.linalg.norm(T.translation - body.T_world_obj.translation))
        turn = float(
            np.degrees(np.arccos(np.clip((np.trace(T.rotation.T @ body.T_world_obj.rotation) - 1) / 2, -1, 1)))
        )
        tilt = float(np.degrees(np.arccos(np.clip(T.rotation[2, 2], -1, 1))))
        visible = int(np.count_nonzero(instance_ids == obj.object_id))
        if (
            obj.transparent
            and visible >= min_pixels
            and moved <= max_move_m
            and turn <= max_turn_deg
            and tilt <= max_tilt_deg
        ):
            targets.append(int(obj.object_id))
    return [b.with_pose(T) for b, T in zip(bodies, res.poses, strict=True)], targets


_COMPLETERS: dict[str, Any] = {}


def completer_for(weights: str | None) -> Any:
    """The depth completer of ``--depth completed`` (cached per weights path; None = the shipped model)."""
    from transgrasp.depth import Completer

    key = str(weights)
    if key not in _COMPLETERS:
        _COMPLETERS[key] = Completer.from_pretrained(weights)
    return _COMPLETERS[key]


def depth_for(sample: Any, depth: str, cfg: CampaignConfig, glass_masks: np.ndarray | None = None) -> np.ndarray:
    """The depth image a trial studies (metres, 0 = missing).

    ``completed``: the sensor's raw depth completed on the rendered RGB, with the ground-truth glass masks
    as the instance prior (the detector is not part of the twin's trials).
    """
    if depth == "gt":
        return np.asarray(sample.depth_gt_m, dtype=np.float32)
    if depth == "raw":
        return np.asarray(sample.depth_raw_m, dtype=np.float32)
    if depth == "completed":
        completer = completer_for(cfg.completion_weights)
        return np.asarray(
            completer(sample.rgb, np.asarray(sample.depth_raw_m, dtype=np.float32), masks=glass_masks), dtype=np.float32
        )
    raise InputError(f"depth must be one of {DEPTHS}, got {depth!r}")


def grasp_record(scored: Any, i: int, T_world_cam: RigidTransform) -> dict[str, Any]:
    """A candidate's pose (camera and world), width, depth and score components, JSON-ready."""
    rec = scored.record(int(i))
    T_cam_grasp = np.asarray(rec["T_cam_grasp"])
    rec["T_world_grasp"] = (T_world_cam.matrix @ T_cam_grasp).tolist()
    return rec


def _prepare(
    sample: Any, scene: Any, depth: str, target: int, cfg: CampaignConfig, seed: int, *, exhaustive: bool = False
) -> tuple[Any, str]:
    """Cloud → candidates → ScoredGrasps of ``target`` through the user's :class:`~transgrasp.pipeline.Pipeline`
    (ground-truth mask of the target, the trial's depth, the bench's known table plane); or (None, reason).

    ``exhaustive``: every component (incl. antipodality and Q1) for every candidate, as calibration labels
    need; otherwise the refiner computes the expensive terms only where its ranking needs them.
    """
    from transgrasp.core.frame import RGBDFrame
    from transgrasp.grasp import RefineConfig, SamplerConfig, TablePlane
    from transgrasp.pipeline import Pipeline, PipelineConfig

    ids = np.asarray(sample.instance_ids)
    glass = np.stack([ids == o.object_id for o in scene.objects if o.transparent]) if depth == "completed" else None
    d = depth_for(sample, depth, cfg, glass)
    # every object's true mask goes in (the others occlude the target and are obstacles); only the target is graded
    present = [o.object_id for o in scene.objects if (ids == o.object_id).any()]
    if target not in present:
        return None, f"object {target} is not visible in the frame"
    masks = np.stack([ids == oid for oid in present])
    k = present.index(target)
    mask = masks[k]
    n = int((mask & (d > 0)).sum())
    if cfg.object_model == "off" and n < cfg.min_cloud_points:
        return None, f"only {n} valid {depth} depth points on object {target} (< {cfg.min_cloud_points})"
    T_wc = scene.T_world_cam
    T_base_cam = RigidTransform(T_wc.rotation, T_wc.translation, "cam", "base")
    # raw depth: the user's default path (the models' depth inside the masks, the raw depth elsewhere); the
    # ground-truth and the completed depth are handed in as they are
    use_models = depth == "raw" and cfg.object_model != "off"
    pipe = Pipeline(
        PipelineConfig(
            segmentation="given",
            depth="model" if use_models else "given",
            depth_fallback="raw",
            object_model=cfg.object_model,
            normals="knn",
            min_object_points=cfg.min_cloud_points,
            max_scene_points=cfg.max_scene_points,
            sampler=SamplerConfig(n_seeds=cfg.n_seeds, seed=int(seed)),
            refine=RefineConfig(top_k=None) if exhaustive else RefineConfig(),
            plan=False,  # the twin plans and executes itself
            seed=int(seed),
        )
    )
    # the sensor's frame: its raw depth is the object models' evidence (the true depth for the gt ablation)
    sensor = np.asarray(sample.depth_gt_m if depth == "gt" else sample.depth_raw_m, dtype=np.float32)
    frame = RGBDFrame(np.asarray(sample.rgb), sensor, scene.intrinsics, nonfinite="zero")
    from transgrasp.datasets import instances_from_masks

    res = pipe(frame, instances=instances_from_masks(masks), depth_m=None if use_models else d, target=k,
               table=TablePlane.from_base_height(0.0, T_base_cam))
    obj = res.objects[k]
    if obj.skipped:
        return None, f"object {target}: {obj.skipped}"
    if obj.scored is None or len(obj.scored) == 0:
        return None, f"grasp:the sampler found no antipodal candidate on object {target}"
    obj.scored.grasps.object_ids = np.full(len(obj.scored), int(target))
    return obj.scored, ""


def pick_candidate(scored: Any, strategy: str) -> tuple[int | None, str]:
    """Index of the candidate a strategy executes (or None and the refusal reason)."""
    if strategy == "raw":
        # The task-agnostic baseline executes the top raw score, gates ignored (as GraspNet's top-1).
        return int(np.argmax(scored.components["raw"])), ""
    if strategy == "refined":
        if len(scored.order) == 0:
            return None, f"refined scoring refused every candidate: {scored.refusal().message}"
        return int(scored.order[0]), ""
    raise InputError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")


def execute_candidate(
    bodies: list[SimBody],
    scored: Any,
    i: int,
    T_world_cam: RigidTransform,
    target: int,
    cfg: CampaignConfig,
    keep_robot: bool = False,
) -> tuple[dict[str, Any], TrialOutcome]:
    """Run the twin trial of candidate ``i`` (camera frame) of ``target``."""
    rec = grasp_record(scored, i, T_world_cam)
    T = np.asarray(rec["T_world_grasp"])
    # Grasp rotations come through float32 arrays; re-orthonormalise (SVD) before planning.
    U, _, Vt = np.linalg.svd(T[:3, :3])
    T_base_grasp = RigidTransform(U @ Vt, T[:3, 3], "grasp", "base")
    out = run_trial(
        bodies,
        target,
        T_base_grasp,
        width_m=float(rec["width_m"]),
        depth_m=float(rec["depth_m"]),
        config=cfg.trial,
        keep_robot=keep_robot,
    )
    return rec, out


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
    sample, scene = generate_scene(seed, scenario, cfg.width, cfg.height, render_rgb=(depth == "completed"))
    bodies, targets = twin_scene(scene, np.asarray(sample.instance_ids))
    timings["scene_s"] = time.perf_counter() - t0
    if not targets:
        raise SceneRejectedError(f"scene {seed}: no stable, upright, visible glass vessel")
    rng = np.random.default_rng([int(seed), 7])
    target = int(targets[int(rng.integers(len(targets)))])
    t0 = time.perf_counter()
    scored, reason = _prepare(sample, scene, depth, target, cfg, seed)
    timings["grasp_s"] = time.perf_counter() - t0
    if scored is None:
        stage, _, why = reason.partition(":") if reason.startswith("grasp:") else ("perception", "", reason)
        out = _failed_outcome(stage, why)
        return [SceneTrial(seed, target, s, depth, None, out, timings) for s in strategies]
    results = []
    for strategy in strategies:
        i, why = pick_candidate(scored, strategy)
        if i is None:
            results.append(SceneTrial(seed, target, strategy, depth, None, _failed_outcome("grasp", why), timings))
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
    on_trial: Any = None,
    keep_first_robot: bool = False,
) -> tuple[list[SceneTrial], list[tuple[int, str]]]:
    """Trials ``k = i, i + N, ...`` (shard ``(i, N)``) of ``n_trials``; trial ``k`` tries the seeds of
    :func:`trial_seeds` until a scene has a vessel to pick (rejected scenes are listed, ``max_scene_tries`` each).

    Shards' outputs concatenate to the unsharded run's.

    Returns:
        (trials, rejected (seed, reason) pairs).
    """
    cfg = cfg or CampaignConfig()
    i_shard, n_shards = shard
    trials: list[SceneTrial] = []
    rejected: list[tuple[int, str]] = []
    for k in range(i_shard, n_trials, n_shards):
        seeds = trial_seeds(k, n_trials, first_seed, cfg.max_scene_tries)
        for seed in seeds:
            try:
                trials += scene_trial(
                    seed, scenario, strategies, depth, cfg, keep_robot=keep_first_robot and k == i_shard
                )
                break
            except SceneRejectedError as exc:
                rejected.append((seed, str(exc)))
        else:
            raise SceneRejectedError(f"trial {k}: none of the scenes {seeds} has a vessel to pick")
        if on_trial is not None:
            on_trial()
    return trials, rejected


def label_candidates(
    seed: int, scenario: str, k: int, depth: str, cfg: CampaignConfig | None = None
) -> list[dict[str, Any]]:
    """Execute up to ``k`` candidates of one scene's target (spread over the raw ranking) → calibration rows."""
    cfg = cfg or CampaignConfig()
    sample, scene = generate_scene(seed, scenario, cfg.width, cfg.height, render_rgb=(depth == "completed"))
    bodies, targets = twin_scene(scene, np.asarray(sample.instance_ids))
    if not targets:
        return []
    target = int(targets[int(np.random.default_rng([int(seed), 7]).integers(len(targets)))])
    scored, _ = _prepare(sample, scene, depth, target, cfg, seed, exhaustive=True)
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


# ------------------------------------------------------------------------- liquid transport (paper Sec. IV-E)
LIQUID_VESSELS = ("erlenmeyer_50ml", "reagent_bottle_100ml")


@dataclass
class LiquidTrial:
    """One liquid transport trial: the issue's ``liquid.json`` row plus the outcome."""

    vessel: str
    fill: float
    outcome: TrialOutcome
    spill_accel_ms2: float | None
    grasp: dict[str, Any] | None

    def to_record(self) -> dict[str, Any]:
        """The ``liquid.json`` row; ``spilled`` is None when the carry never happened (see ``details``)."""
        liquid = next((s for s in self.outcome.evaluation.stages if s.stage == "liquid"), None)
        spilled = None if liquid is None else (not liquid.ok)
        return {
            "vessel": self.vessel,
            "fill": float(self.fill),
            "spilled": spilled,
            "margin_m": self.outcome.evaluation.spill_margin_m,
            "spill_accel_ms2": self.spill_accel_ms2,
            "slip_mm": _finite(self.outcome.evaluation.slip_mm),
        }

    def details(self) -> dict[str, Any]:
        """Reason, stages, grasp and timings of the trial."""
        return {"vessel": self.vessel, "fill": float(self.fill), "grasp": self.grasp, **self.outcome.to_record()}


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def liquid_trial(
    vessel_name: str,
    fill: float,
    *,
    transport_m: float = 0.30,
    velocity_mps: float = 0.5,
    acceleration_mps2: float = 1.0,
    seed: int = 0,
    cfg: CampaignConfig | None = None,
    keep_robot: bool = False,
) -> LiquidTrial:
    """The paper's transport test: a lone upright vessel at ``fill``, grasped by the refined grasp computed
    from its ground-truth view, carried ``transport_m`` horizontally at ``velocity_mps`` / ``acceleration_mps2``.

    The planner is told *not* to slow the transport for the liquid (the test is whether this motion
    spills); the slosh model is fed the executed vessel trajectory from the twin.
    """
    from dataclasses import replace

    from transgrasp.execution.slosh import spill_acceleration
    from transgrasp.geometry import PointCloud, backproject, fit_object_frame
    from transgrasp.grasp import RefineConfig, SamplerConfig, TablePlane, sample_antipodal_grasps, score_grasps
    from transgrasp.labware import make_vessel
    from transgrasp.sim.labware_adapter import vessel_to_body
    from transgrasp.sim.views import gt_view
    from transgrasp.synth.camera import d435_intrinsics, look_at

    cfg = cfg or CampaignConfig()
    vessel = make_vessel(vessel_name)
    T_world_obj = RigidTransform(np.eye(3), np.zeros(3), "obj", "world")
    body = vessel_to_body(vessel, object_id=1, fill_fraction=fill, T_world_obj=T_world_obj)
    if body.liquid_depth_m <= 0:
        raise InputError(f"fill {fill} leaves no liquid in {vessel_name}; use a fill in (0, 1]")
    intr = d435_intrinsics(cfg.width, cfg.height)
    # An eye-in-hand view from the robot's side, 0.55 m away, 40° above the table.
    T_world_cam = look_at(np.array([-0.42, 0.0, 0.40]), np.array([0.0, 0.0, 0.5 * vessel.height_m]))
    depth, ids = gt_view([(1, vessel.glass_mesh())], intr, T_world_cam)
    mask = (ids == 1) & (depth > 0)
    pts = backproject(depth, intr, mask=mask)
    table = TablePlane.from_base_height(
        0.0, RigidTransform(T_world_cam.rotation, T_world_cam.translation, "cam", "base")
    )
    cloud = PointCloud(pts, frame="cam").with_knn_normals()
    geometry = fit_object_frame(cloud, up_hint=table.normal)
    scene_pts = backproject(depth, intr, mask=depth > 0)
    if len(scene_pts) > cfg.max_scene_points:
        scene_pts = scene_pts[np.random.default_rng(seed).choice(len(scene_pts), cfg.max_scene_points, replace=False)]
    grasps = sample_antipodal_grasps(
        cloud, SamplerConfig(n_seeds=cfg.n_seeds, seed=int(seed)), scene_points=scene_pts, table=table, object_id=1
    )
    radius, depth_l, freeboard = body.liquid_radius_m, body.liquid_depth_m, body.freeboard_m
    a_spill = spill_acceleration(radius, depth_l, freeboard, distance_m=transport_m, max_velocity_mps=velocity_mps)
    spill_a = None if not np.isfinite(a_spill) else float(a_spill)
    if len(grasps) == 0:
        return LiquidTrial(vessel_name, fill, _failed_outcome("grasp", "the sampler found no candidate"), spill_a, None)
    scored = score_grasps(grasps, cloud, geometry, RefineConfig(), scene_points=scene_pts, table=table)
    i, why = pick_candidate(scored, "refined")
    if i is None:
        return LiquidTrial(vessel_name, fill, _failed_outcome("grasp", why), spill_a, None)
    ex = cfg.trial.execution
    jerk = ex.limits.max_jerk_mps3 * acceleration_mps2 / ex.limits.max_acceleration_mps2
    ex = replace(
        ex,
        limits=replace(
            ex.limits, max_velocity_mps=velocity_mps, max_acceleration_mps2=acceleration_mps2, max_jerk_mps3=jerk
        ),
        plan=replace(ex.plan, transport_m=transport_m),
        slosh=replace(ex.slosh, limit_acceleration=False, margin_m=0.0),
    )
    # The planner must not slow this motion down, so its own slosh check is moot: the twin's liquid stage
    # judges the spill from the executed trajectory.
    trial_cfg = replace(cfg.trial, execution=ex, slosh_check_plan=False)
    rec, out = execute_candidate(
        [body], scored, i, T_world_cam, 1, replace(cfg, trial=trial_cfg), keep_robot=keep_robot
    )
    return LiquidTrial(vessel_name, fill, out, spill_a, rec)
