"""The built-in demo (``make demo``): a synthetic clutter scene through the whole pipeline into the twin.

1. Build the labware catalogue and draw it (``labware.png``).
2. Generate a clutter scene: MuJoCo-settled vessels and distractors, Mitsuba-rendered glass, the
   D435-like raw depth (``transgrasp.synth``).
3. Run the pipeline on the rendered frame with its own perception: the shipped detector's masks →
   one-view object models on the fitted bench plane (the raw depth as evidence; the depth network
   fills what no model explains) → antipodal candidates → geometry–physics refinement and safety
   gates → plan. Without shipped detector weights (a fresh checkout before training) the demo says
   so and uses the scene's ground-truth masks instead. ``oracle=True`` repeats the scene with the
   ground-truth masks and depth as a comparison.
4. Execute the chosen grasp in the MuJoCo digital twin and judge it with the paper's criteria.
5. Write ``report.png`` / ``report.html`` / ``result.json`` and print a one-screen summary.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from transgrasp.core.frame import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.core.transform import RigidTransform

__all__ = ["DEMO_SEED", "DemoResult", "match_instances_to_ids", "run_demo"]

#: The scene the demo shows by default (a clutter scene with several upright glass vessels).
DEMO_SEED = 7


@dataclass(frozen=True)
class DemoResult:
    out_dir: Path
    files: dict[str, Path]
    status: str
    trial: dict[str, Any] | None
    notes: list[str]


def match_instances_to_ids(inst: Instances, instance_ids: np.ndarray) -> list[int | None]:
    """For each detected mask, the ground-truth object id it overlaps most (IoU ≥ 0.3), else None."""
    out: list[int | None] = []
    ids = [int(v) for v in np.unique(instance_ids) if v != 0]
    for m in inst.masks:
        best, best_iou = None, 0.3
        for oid in ids:
            gt = instance_ids == oid
            iou = float((m & gt).sum()) / max(float((m | gt).sum()), 1.0)
            if iou > best_iou:
                best, best_iou = oid, iou
        out.append(best)
    return out


def _gt_instances(sample: Any, scene: Any) -> Instances:
    from transgrasp.datasets import instances_from_masks

    glass = [o for o in scene.objects if o.transparent and np.any(sample.instance_ids == o.object_id)]
    masks = (
        np.stack([sample.instance_ids == o.object_id for o in glass])
        if glass
        else np.zeros((0, *sample.instance_ids.shape), bool)
    )
    return instances_from_masks(masks)


def _liquids(inst: Instances, sample: Any) -> dict[int, tuple[Any, float]]:
    from transgrasp.labware import Vessel

    by_id = {int(o["id"]): o for o in sample.meta["objects"]}
    out: dict[int, tuple[Any, float]] = {}
    for i, oid in enumerate(match_instances_to_ids(inst, sample.instance_ids)):
        meta = by_id.get(oid) if oid is not None else None
        if meta is not None and "vessel" in meta and float(meta.get("fill_fraction", 0.0)) > 0:
            out[i] = (Vessel.from_dict(meta["vessel"]), float(meta["fill_fraction"]))
    return out


def run_demo(
    out_dir: str | Path = "runs/demo",
    *,
    seed: int = DEMO_SEED,
    scenario: str = "clutter",
    width: int = 640,
    height: int = 480,
    console: Console | None = None,
    oracle: bool = False,
) -> DemoResult:
    """Run the demo into ``out_dir``; returns where everything went and how the trial ended."""
    from transgrasp.assets import DEPTH_LITE, DET_LITE, shipped
    from transgrasp.labware import render_catalogue_png
    from transgrasp.pipeline import PipelineConfig
    from transgrasp.sim.trial import default_execution_config
    from transgrasp.trials.scenes import generate_scene

    console = console or Console()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    t_start = time.perf_counter()

    render_catalogue_png(out / "labware.png", fill=0.5)
    with console.status(f"rendering synthetic {scenario} scene {seed} at {width}x{height} (Mitsuba glass, D435 depth)"):
        t0 = time.perf_counter()
        sample, scene = generate_scene(seed, scenario, width, height, render_rgb=True)
        t_scene = time.perf_counter() - t0
    T_wc = scene.T_world_cam
    T_base_cam = RigidTransform(T_wc.rotation, T_wc.translation, from_frame="cam", to_frame="base")
    frame = RGBDFrame(sample.rgb, sample.depth_raw_m, scene.intrinsics, T_base_cam=T_base_cam)

    have_det, have_depth = shipped(DET_LITE), shipped(DEPTH_LITE)
    from transgrasp.shape.verify import VerifyConfig

    cfg = PipelineConfig(
        segmentation="given",  # detected below (or ground truth) so the liquids can be matched to instances
        verify=VerifyConfig(mode="on" if have_det else "off"),  # the detector's masks go through the checks
        depth="model",
        depth_fallback="network" if have_depth else "classical",
        execution=default_execution_config(),  # the twin's arm: shoulder 0.45 m behind the bench origin
    )
    if not have_det:
        notes.append("no shipped detector weights: ground-truth masks of the glass stand in for TransGraspNet-Det")
    if not have_depth:
        notes.append("no shipped depth weights: the classical fill completes what no object model explains")
    result, files, trial_record, gt_ids = _pass(
        console,
        out,
        cfg,
        frame,
        sample,
        scene,
        T_base_cam,
        use_det=have_det,
        oracle=False,
        notes=notes,
        extra={"scene": {"seed": seed, "scenario": scenario, "render_s": round(t_scene, 3)}},
    )
    files["labware"] = out / "labware.png"
    _summary(console, result, gt_ids, trial_record, files, time.perf_counter() - t_start)
    if oracle:
        console.rule("the same scene with ground-truth masks and depth (oracle perception, for comparison)")
        oracle_notes = ["oracle perception: ground-truth masks and depth stand in for the networks"]
        o_result, o_files, o_trial, o_ids = _pass(
            console,
            out / "oracle",
            cfg,
            frame,
            sample,
            scene,
            T_base_cam,
            use_det=False,
            oracle=True,
            notes=oracle_notes,
            extra={"scene": {"seed": seed, "scenario": scenario}},
        )
        _summary(console, o_result, o_ids, o_trial, o_files, time.perf_counter() - t_start)
        files.update({f"oracle_{k}": v for k, v in o_files.items()})
    return DemoResult(out, files, result.status, trial_record, result.notes)


def _pass(
    console: Console,
    out: Path,
    cfg: Any,
    frame: RGBDFrame,
    sample: Any,
    scene: Any,
    T_base_cam: RigidTransform,
    *,
    use_det: bool,
    oracle: bool,
    notes: list[str],
    extra: dict[str, Any],
) -> tuple[Any, dict[str, Path], dict[str, Any] | None, list[int | None]]:
    """One run of the pipeline on the demo frame (networks or ground truth), its twin trial and its report."""
    from dataclasses import replace

    from transgrasp.core.io import read_rgb
    from transgrasp.perception.inference import Segmenter
    from transgrasp.pipeline import Pipeline
    from transgrasp.results import write_outputs
    from transgrasp.sim.render import KeyframeUnavailableError, render_keyframes
    from transgrasp.sim.scenes import twin_scene
    from transgrasp.sim.trial import run_trial

    with console.status("running the pipeline" + (" (ground truth)" if oracle else " (own perception)")):
        pipe = Pipeline.from_pretrained(config=replace(cfg, depth="given") if oracle else cfg)
        t0 = time.perf_counter()
        instances = Segmenter.from_pretrained()(frame.rgb) if use_det else _gt_instances(sample, scene)
        t_seg = time.perf_counter() - t0 if use_det else 0.0
        # the operator knows what each vessel holds: pass it on for the liquid-aware CoM and the slosh check
        result = pipe(
            frame,
            instances=instances,
            depth_m=sample.depth_gt_m if oracle else None,
            liquids=_liquids(instances, sample),
        )
    result.notes[:0] = notes
    result.timings_s["segmentation"] = round(t_seg, 6)
    result.timings_s["total"] = round(sum(v for k, v in result.timings_s.items() if k != "total"), 6)
    trial_record: dict[str, Any] | None = None
    keyframes: list[tuple[str, np.ndarray]] = []
    gt_ids = match_instances_to_ids(result.instances, sample.instance_ids)
    if result.chosen is not None and result.chosen_object is not None:
        target_id = gt_ids[result.chosen_object]
        with console.status("executing the chosen grasp in the MuJoCo twin"):
            bodies, _ = twin_scene(scene, sample.instance_ids)
            g = result.chosen
            T_base_grasp = T_base_cam @ g.pose("grasp")
            U, _, Vt = np.linalg.svd(T_base_grasp.rotation)  # float32 round trips: re-orthonormalise
            T_base_grasp = RigidTransform(U @ Vt, T_base_grasp.translation, "grasp", "base")
            if target_id is not None and target_id in [b.object_id for b in bodies]:
                outcome = run_trial(bodies, target_id, T_base_grasp, width_m=g.width, depth_m=g.depth, keep_robot=True)
                trial_record = outcome.to_record()
                try:
                    paths = render_keyframes(outcome.robot, out / "keyframes", target_id=target_id)
                    keyframes = [(p.stem.split("_", 1)[-1], read_rgb(p)) for p in paths if p.stem != "strip"]
                except KeyframeUnavailableError as exc:
                    result.notes.append(str(exc))
            else:
                trial_record = {
                    "success": False,
                    "failed_stage": "perception",
                    "reason": "the chosen instance matches no graspable object of the scene",
                }
    files = write_outputs(
        result, out, depth_gt_m=sample.depth_gt_m, keyframes=keyframes, extra={"trial": trial_record, **extra}
    )
    return result, files, trial_record, gt_ids


def _summary(
    console: Console,
    result: Any,
    gt_ids: list[int | None],
    trial: dict[str, Any] | None,
    files: dict[str, Path],
    elapsed: float,
) -> None:
    t = Table(title="objects found")
    for col in ("#", "scene id", "score", "radius mm", "height mm", "best S_final", "outcome"):
        t.add_column(col, justify="right")
    for obj in result.objects:
        geo = obj.geometry
        best = obj.best_final_score()
        outcome = (
            "chosen"
            if result.chosen_object == obj.index
            else (obj.skipped or (obj.choice.message if obj.choice is not None and obj.chosen is None else "candidate"))
        )
        t.add_row(
            str(obj.index + 1),
            str(gt_ids[obj.index]),
            f"{obj.score:.2f}",
            f"{geo.radius * 1e3:.1f}" if geo else "-",
            f"{geo.height * 1e3:.0f}" if geo else "-",
            f"{best:.2f}" if np.isfinite(best) else "-",
            outcome[:60],
        )
    console.print(t)
    if result.chosen is not None:
        sc = result.objects[result.chosen_object].scored
        i = int(sc.order[0])
        comps = ", ".join(
            f"{k} {sc.components[k][i]:.2f}" for k in ("raw", "radial", "angle", "centroid", "anti", "q", "final")
        )
        console.print(
            f"[bold green]grasp chosen[/] on #{result.chosen_object + 1}: tilt {sc.components['tilt_deg'][i]:.1f}°, "
            f"axial offset {sc.components['axial_offset_m'][i] * 1e3:.1f} mm, "
            f"width {result.chosen.width * 1e3:.0f} mm — {comps}"
        )
    else:
        console.print("[bold red]refused[/]: " + "; ".join(result.reasons))
    if trial is not None:
        ok = trial.get("success")
        console.print(
            f"twin trial: [bold {'green' if ok else 'red'}]{'success' if ok else 'failed'}[/]"
            + ("" if ok else f" at {trial.get('failed_stage')}: {trial.get('reason', '')}")
            + (f", slip {trial['slip_mm']:.1f} mm" if trial.get("slip_mm") is not None else "")
            + (f", max tilt {trial['max_tilt_deg']:.1f}°" if trial.get("max_tilt_deg") is not None else "")
        )
    console.print("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in result.timings_s.items()))
    for note in result.notes:
        console.print(f"[dim]note: {note}[/]")
    console.print(f"[bold]report:[/] {files['report']}  (html: {files['report_html']}) — demo took {elapsed:.0f} s")
