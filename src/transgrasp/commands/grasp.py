"""``transgrasp grasp``: a safe grasp (or a reasoned refusal) for your camera frame.

Reads PNG/JPG colour, 16-bit PNG / EXR / NPY depth and intrinsics as yaml/json/npy/mat
(the ClearGrasp, TransCG and GraspNet-1Billion layouts work unchanged) and writes into
``--out``: ``result.json``, ``grasps.npy`` (graspnetAPI layout, score = S_final),
``depth_completed.png`` (16-bit, metres x ``depth_scale`` given in result.json), ``depth_source.png``
(8-bit: 0 missing, 1 measured, 2 object model, 3 completed by the network/classical fill),
``instances.png`` (16-bit instance ids matching ``objects``), ``report.png``, ``report.html`` and
``config.yaml`` (the resolved pipeline config the run used: the ``--config`` file, flags and ``--set`` applied).
A refusal is a normal outcome (exit code 0, ``status: refused`` with reasons); malformed
input is an error (exit code 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

CONFIG_NAME = "config.yaml"
"""The resolved :class:`~transgrasp.pipeline.PipelineConfig` of a run, beside ``result.json``."""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "grasp",
        help="plan a safe grasp for an RGB-D frame (files or --realsense)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = p.add_argument_group("input")
    src.add_argument("--rgb", type=Path, help="colour image (PNG/JPG)")
    src.add_argument("--depth", type=Path, help="depth image (16-bit PNG, EXR in metres, or NPY)")
    src.add_argument(
        "--intrinsics", type=Path, help="intrinsics (.yaml ClearGrasp, .json, .npy TransCG, .mat GraspNet)"
    )
    scale = src.add_mutually_exclusive_group()
    scale.add_argument(
        "--depth-scale", type=float, help="depth units per metre of an integer depth image (default 1000)"
    )
    scale.add_argument("--depth-unit", choices=("mm", "cm", "m"), help="unit of the depth file instead of a scale")
    src.add_argument(
        "--nan-as-missing", action="store_true", help="treat NaN/inf depth as missing (0) instead of failing"
    )
    src.add_argument(
        "--T-base-cam", dest="T_base_cam", type=Path, help="4x4 camera pose in the robot base (enables the plan)"
    )
    src.add_argument("--masks", type=Path, help="instance-id PNG from your own segmenter (skips the detector)")
    src.add_argument("--realsense", action="store_true", help="capture one frame from an attached RealSense instead")
    sel = p.add_argument_group("what to grasp")
    tgt = sel.add_mutually_exclusive_group()
    tgt.add_argument("--target", type=int, help="instance id (as in instances.png, 1-based) to grasp; default: best")
    tgt.add_argument("--all", action="store_true", help="report each object's best grasp, not only the overall best")
    stage = p.add_argument_group("stages")
    stage.add_argument(
        "--depth-source",
        choices=("model", "network", "classical", "raw"),
        default="model",
        help="depth: 'model' (default) renders each object's one-view model and fills what no model explains with "
        "--depth-fallback; or the network, the classical fill, or the raw sensor depth",
    )
    stage.add_argument(
        "--depth-fallback",
        choices=("classical", "network", "raw"),
        default="classical",
        help="with --depth-source model: how pixels no model explains are completed (default classical)",
    )
    stage.add_argument(
        "--no-model",
        action="store_true",
        help="plan on the per-pixel depth only (no one-view object models): the ablation of the model stage",
    )
    stage.add_argument("--det-weights", type=Path, help="detector run/weights (default: shipped)")
    stage.add_argument("--depth-weights", type=Path, help="depth run/weights (default: shipped)")
    stage.add_argument("--config", type=Path, help="pipeline config YAML (see configs/pipeline_default.yaml)")
    stage.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. --set refine.gates.max_tilt_deg=20",
    )
    p.add_argument("--out", type=Path, default=Path("runs/grasp"), help="output folder (default: runs/grasp)")
    p.add_argument("--no-report", action="store_true", help="skip report.png / report.html")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from transgrasp.core.config import apply_overrides, load_yaml, save_yaml
    from transgrasp.core.errors import InputError
    from transgrasp.core.io import check_output_path, ensure_output_dir
    from transgrasp.frame_io import capture_realsense, instances_from_id_image, load_frame, load_transform
    from transgrasp.pipeline import Pipeline, PipelineConfig
    from transgrasp.results import write_outputs

    console = Console()
    notes: list[str] = []
    check_output_path(args.out, folder=True)
    if args.target is not None and args.target < 1:
        raise InputError(f"--target is a 1-based instance id (as in instances.png), got {args.target}")
    for flag, weights in (("--det-weights", args.det_weights), ("--depth-weights", args.depth_weights)):
        if weights is not None and not weights.exists():
            raise InputError(f"{flag} {weights} not found; give a run folder or .safetensors (or omit it: shipped)")
    if args.realsense:
        if args.rgb or args.depth or args.intrinsics:
            raise InputError("give either --realsense or --rgb/--depth/--intrinsics, not both")
        frame = capture_realsense()
        if args.T_base_cam:
            from transgrasp.core.frame import RGBDFrame

            frame = RGBDFrame.from_checked_depth(
                frame.rgb, frame.depth_m, frame.intrinsics, load_transform(args.T_base_cam)
            )
    else:
        missing = [n for n in ("rgb", "depth", "intrinsics") if getattr(args, n) is None]
        if missing:
            raise InputError(f"missing {', '.join('--' + m for m in missing)} (or use --realsense)")
        frame, notes = load_frame(
            args.rgb,
            args.depth,
            args.intrinsics,
            depth_scale=args.depth_scale,
            depth_unit=args.depth_unit,
            nan_as_missing=args.nan_as_missing,
            T_base_cam_path=args.T_base_cam,
        )
    cfg = load_yaml(PipelineConfig, args.config) if args.config else PipelineConfig()
    cfg.depth = args.depth_source
    cfg.depth_fallback = args.depth_fallback
    if args.no_model:
        cfg.object_model = "off"
    instances = None
    if args.masks:
        cfg.segmentation = "given"
        instances = instances_from_id_image(args.masks, frame.shape)
        if args.target is not None and args.target > len(instances):
            raise InputError(
                f"--target {args.target}: {args.masks} holds {len(instances)} instance(s), ids 1..{len(instances)}"
            )
    cfg = apply_overrides(cfg, args.overrides)
    ensure_output_dir(args.out)
    with console.status("loading models" if cfg.segmentation == "network" or cfg.depth_stage() == "network"
                        else "starting"):
        pipe = Pipeline.from_pretrained(args.det_weights, args.depth_weights, config=cfg)
    with console.status("running the pipeline"):
        target = None if args.target is None else args.target - 1
        result = pipe(frame, instances=instances, target=target)
    result.notes[:0] = notes
    files = write_outputs(result, args.out, report=not args.no_report, all_objects=args.all)
    files["config"] = args.out / CONFIG_NAME
    save_yaml(pipe.config, files["config"])
    _print_summary(console, result, files)
    return 0


def _print_summary(console: Any, result: Any, files: dict[str, Path]) -> None:
    from rich.table import Table

    if result.status == "ok":
        obj = result.objects[result.chosen_object]
        sc = obj.scored
        i = int(sc.order[0])
        comps = ", ".join(
            f"{k} {sc.components[k][i]:.2f}" for k in ("raw", "radial", "angle", "centroid", "anti", "q", "final")
        )
        console.print(
            f"[bold green]OK[/]: grasp object #{obj.index + 1}, width {result.chosen.width * 1e3:.1f} mm; {comps}"
        )
    else:
        console.print("[bold red]REFUSED[/]: " + "; ".join(result.reasons))
    t = Table(title="timings (s)")
    for k in result.timings_s:
        t.add_column(k, justify="right")
    t.add_row(*(f"{v:.3f}" for v in result.timings_s.values()))
    console.print(t)
    for note in result.notes:
        console.print(f"[dim]note: {note}[/]")
    console.print("wrote " + ", ".join(str(p) for p in files.values()))
