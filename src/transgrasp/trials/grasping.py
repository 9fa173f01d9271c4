"""One trial's grasp: the user's :class:`~transgrasp.pipeline.Pipeline` on the generated frame, the candidate a
strategy picks, and its execution in the twin.

Convention
----------
World = base = synth world (table top z = 0). Grasps come out in the camera frame and are moved
to the world with the scene's ``T_world_cam``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.criteria import StageResult, TrialEvaluation
from transgrasp.sim.trial import TrialOutcome, run_trial
from transgrasp.trials.config import DEPTHS, STRATEGIES, CampaignConfig

__all__ = [
    "completer_for",
    "depth_for",
    "execute_candidate",
    "failed_outcome",
    "grasp_record",
    "pick_candidate",
    "prepare_candidates",
]


def failed_outcome(stage: str, reason: str) -> TrialOutcome:
    ev = TrialEvaluation([StageResult(stage, False, reason)], float("nan"), float("nan"), None, None)
    return TrialOutcome(ev, None, None, 0.0, 0.0, {})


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


def prepare_candidates(
    sample: Any, scene: Any, depth: str, target: int, cfg: CampaignConfig, seed: int, *, exhaustive: bool = False
) -> tuple[Any, str]:
    """Cloud → candidates → ScoredGrasps of ``target`` through the user's :class:`~transgrasp.pipeline.Pipeline`
    (ground-truth mask of the target, the trial's depth, the bench's known table plane); or (None, reason).

    ``exhaustive``: every component (incl. antipodality and Q1) for every candidate, as calibration labels
    need; otherwise the refiner computes the expensive terms only where its ranking needs them.
    """
    from transgrasp.datasets import instances_from_masks
    from transgrasp.pipeline import Pipeline

    if cfg.masks == "network":
        return _network_candidates(sample, scene, depth, target, cfg, seed)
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
    pipe = Pipeline(_pipeline_config(cfg, depth, seed, "given", exhaustive=exhaustive))
    frame, table = _sensor_frame(sample, scene, depth)
    # the models' depth (raw) is the pipeline's own; the true and the completed depth are handed in
    res = pipe(frame, instances=instances_from_masks(masks), depth_m=None if pipe.config.depth == "model" else d,
               target=k, table=table)
    return _target_candidates(res.objects[k], target)


def _pipeline_config(cfg: CampaignConfig, depth: str, seed: int, segmentation: str, *,
                     exhaustive: bool = False) -> Any:
    """The pipeline a trial runs: raw depth takes the user's default path (the models' depth inside the masks, the
    raw depth elsewhere); the ground-truth and the completed depth are handed in as they are."""
    from transgrasp.grasp import RefineConfig, SamplerConfig
    from transgrasp.pipeline import PipelineConfig

    use_models = depth == "raw" and cfg.object_model != "off"
    return PipelineConfig(
        segmentation=segmentation,  # type: ignore[arg-type]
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


def _sensor_frame(sample: Any, scene: Any, depth: str) -> tuple[Any, Any]:
    """The sensor's frame (its raw depth is the object models' evidence; the true depth for the gt ablation) and the
    bench's known plane in the camera frame."""
    from transgrasp.core.frame import RGBDFrame
    from transgrasp.grasp import TablePlane

    T_wc = scene.T_world_cam
    T_base_cam = RigidTransform(T_wc.rotation, T_wc.translation, "cam", "base")
    sensor = np.asarray(sample.depth_gt_m if depth == "gt" else sample.depth_raw_m, dtype=np.float32)
    frame = RGBDFrame(np.asarray(sample.rgb), sensor, scene.intrinsics, nonfinite="zero")
    return frame, TablePlane.from_base_height(0.0, T_base_cam)


def _target_candidates(obj: Any, target: int) -> tuple[Any, str]:
    """The target's scored candidates (object ids set to the scene's), or (None, reason)."""
    if obj.skipped:
        return None, f"object {target}: {obj.skipped}"
    if obj.scored is None or len(obj.scored) == 0:
        return None, f"grasp:the sampler found no antipodal candidate on object {target}"
    obj.scored.grasps.object_ids = np.full(len(obj.scored), int(target))
    return obj.scored, ""


_NETWORK_PIPELINES: dict[tuple[Any, ...], Any] = {}

NETWORK_MATCH_IOU = 0.5
"""The target counts as detected when a kept detection's mask overlaps its true mask by this IoU (the real-frame
benchmark's "found")."""


def _network_candidates(
    sample: Any, scene: Any, depth: str, target: int, cfg: CampaignConfig, seed: int
) -> tuple[Any, str]:
    """``--masks network``: the user's default pipeline on the rendered frame — the shipped detector, the
    consistency stage (with the recovery from the depth), the one-view models on the raw depth — and the scored
    candidates of the kept detection that is the target (mask IoU >= ``NETWORK_MATCH_IOU``); or (None, reason)."""
    from transgrasp.pipeline import Pipeline

    if depth not in ("raw", "gt"):
        raise InputError(f"--masks network runs with --depth raw or gt, got {depth!r}")
    key = (depth, cfg.object_model, cfg.min_cloud_points, cfg.max_scene_points, cfg.n_seeds, int(seed))
    pipe = _NETWORK_PIPELINES.get(key)
    if pipe is None:
        pipe = Pipeline.from_pretrained(config=_pipeline_config(cfg, depth, seed, "network"))
        _NETWORK_PIPELINES.clear()  # one at a time: each holds the detector
        _NETWORK_PIPELINES[key] = pipe
    frame, table = _sensor_frame(sample, scene, depth)
    res = pipe(frame, depth_m=None if pipe.config.depth == "model" else frame.depth_m, table=table)
    true = np.asarray(sample.instance_ids) == target
    if not true.any():
        return None, f"object {target} is not visible in the frame"
    ious = [float((m & true).sum() / (m | true).sum()) for m in res.instances.masks]
    if not ious or max(ious) < NETWORK_MATCH_IOU:
        best = f"{max(ious):.2f}" if ious else "none"
        return None, (f"the detector and the consistency stage did not find object {target} "
                      f"(best kept mask IoU {best}, need {NETWORK_MATCH_IOU})")
    return _target_candidates(res.objects[int(np.argmax(ious))], target)


def pick_candidate(scored: Any, strategy: str) -> tuple[int | None, str]:
    """Index of the candidate a strategy executes (or None and the refusal reason)."""
    if strategy == "raw":
        # The task-agnostic baseline executes the top raw score, gates ignored (as GraspNet's top-1), among the
        # generator's own candidates (the refiner's side sweep is part of the refined strategy only).
        given = np.flatnonzero(scored.given)
        if given.size == 0:
            return None, "the sampler found no antipodal candidate (the side sweep belongs to the refined strategy)"
        return int(given[np.argmax(scored.components["raw"][given])]), ""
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
    """Run the twin trial of candidate ``i`` (camera frame) of ``target``.

    The gripper comes in opened to the grasp's own width (pads ``clearance`` off the object), the opening whose
    fingers the collision gate tested along the approach path, unless the campaign's plan names an opening
    (``trial.execution.plan.open_width_m``): opened to the full stroke, a 45 mm grasp of a crowded vessel would
    come in with its fingers 20 mm farther out on each side than the gate checked, into a neighbour.
    """
    rec = grasp_record(scored, i, T_world_cam)
    T = np.asarray(rec["T_world_grasp"])
    # Grasp rotations come through float32 arrays; re-orthonormalise (SVD) before planning.
    U, _, Vt = np.linalg.svd(T[:3, :3])
    T_base_grasp = RigidTransform(U @ Vt, T[:3, 3], "grasp", "base")
    trial_cfg = cfg.trial
    if trial_cfg.execution.plan.open_width_m is None:
        plan_cfg = replace(trial_cfg.execution.plan, open_width_m=float(rec["width_m"]))
        trial_cfg = replace(trial_cfg, execution=replace(trial_cfg.execution, plan=plan_cfg))
    out = run_trial(
        bodies,
        target,
        T_base_grasp,
        width_m=float(rec["width_m"]),
        depth_m=float(rec["depth_m"]),
        config=trial_cfg,
        keep_robot=keep_robot,
    )
    return rec, out
