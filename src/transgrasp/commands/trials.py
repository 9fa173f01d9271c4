"""``transgrasp trials``: grasp trials in the MuJoCo twin — success-rate table, liquid transport, calibration labels."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from transgrasp.core.errors import InputError

SCENARIOS = ("single", "clutter")
STRATEGIES = ("raw", "refined")
DEPTHS = ("gt", "raw", "completed")
MASKS = ("given", "network")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "trials",
        help="run pick-transport-place trials in the MuJoCo twin and print the paper-style success table",
        description=(
            "Trials on freshly generated synthetic scenes (one target vessel per scene, seeds from S on; a scene "
            "with no stable upright glass vessel is replaced by the next seed): "
            "grasp candidates from the target's cloud, chosen by each strategy, executed in the MuJoCo twin "
            "and judged stage by stage (perception, grasp, transport, placement, liquid). Writes DIR/trials.json "
            "(issue schema) and DIR/trials_details.json (reasons, per-stage values, timings, config). "
            "--liquid runs the paper's liquid transport test instead (DIR/liquid.json); "
            "--label-candidates K executes K candidates per scene and writes DIR/labels.csv for `transgrasp calibrate`."
            " Each finished trial (or labelled scene) is kept in DIR/records/: a stopped run, rerun with the same "
            "arguments, resumes where it stopped and writes the files an uninterrupted run writes."
        ),
    )
    p.add_argument("--scenario", choices=SCENARIOS, default="single", help="single vessel or clutter (default single)")
    p.add_argument("--trials", type=int, default=20, metavar="N", help="number of scenes (default 20)")
    p.add_argument(
        "--strategy",
        choices=(*STRATEGIES, "both"),
        default="both",
        help="raw (task-agnostic top-1), refined (S_final + gates) or both side by side (default)",
    )
    p.add_argument(
        "--depth",
        choices=DEPTHS,
        default="gt",
        help="depth the grasp is computed from: synth ground truth, D435 sensor model, or completed (default gt)",
    )
    p.add_argument(
        "--masks",
        choices=MASKS,
        default=None,
        help="instance masks: the scene's true masks (given, default) or the shipped detector with the consistency "
        "stage on the rendered RGB (network: the target must be found, else the trial fails at perception; "
        "compare with given-mask trials on the same renders: --masks given --set render_rgb=true)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="first scene seed (default 0)")
    p.add_argument("--out", type=Path, default=Path("runs/trials"), metavar="DIR", help="output folder")
    p.add_argument(
        "--liquid",
        action="store_true",
        help="the paper's liquid test: 50 ml Erlenmeyer and 100 ml bottle at 50%% fill, 30 cm at 0.5 m/s, 1 m/s^2",
    )
    p.add_argument("--fill", type=float, default=0.5, help="fill fraction for --liquid (default 0.5)")
    p.add_argument("--accel", type=float, default=1.0, help="transport acceleration for --liquid, m/s^2 (default 1.0)")
    p.add_argument("--velocity", type=float, default=0.5, help="transport speed for --liquid, m/s (default 0.5)")
    p.add_argument(
        "--label-candidates",
        type=int,
        default=0,
        metavar="K",
        help="execute K candidates per scene and write DIR/labels.csv (score components + success)",
    )
    p.add_argument("--keyframes", action="store_true", help="render keyframe PNGs of the first trial (needs OpenGL)")
    p.add_argument(
        "--config", type=Path, default=None, help="YAML preset (configs/sim_*.yaml) for the twin and criteria"
    )
    p.add_argument(
        "--shard",
        default=None,
        metavar="i/N",
        help="run only trials k = i, i+N, ... (fan out over N jobs; trial k's scene seeds do not depend on N)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field, e.g. --set trial.grip_force_n=5 (repeatable)",
    )
    p.add_argument(
        "--completion-weights",
        type=Path,
        default=None,
        help="depth-completion weights for --depth completed (default: the shipped model)",
    )
    p.set_defaults(func=run, resume_hint="finished trials are kept in --out: rerun the same command to resume")


def _load_config(path: Path | None) -> Any:
    from transgrasp.core.config import load_yaml
    from transgrasp.trials.config import CampaignConfig

    if path is None:
        return CampaignConfig()
    if not path.exists():
        raise InputError(f"config {path} does not exist; see configs/sim_*.yaml")
    return load_yaml(CampaignConfig, path)


def _table(title: str, header: list[str], rows: list[list[str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title)
    for i, h in enumerate(header):
        t.add_column(h, justify="left" if i == 0 else "right", no_wrap=i == 0)
    for r in rows:
        t.add_row(*r)
    Console().print(t)


def _progress() -> Any:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())


def run(args: argparse.Namespace) -> int:
    import math

    from transgrasp.core.config import to_dict
    from transgrasp.core.io import atomic_save_json, check_output_path, ensure_output_dir, remove_temporaries
    from transgrasp.trials.store import RECORDS_DIR

    if args.trials < 1:
        raise InputError(f"--trials must be >= 1, got {args.trials}")
    if args.label_candidates < 0:
        raise InputError(f"--label-candidates must be >= 0 (0 = off), got {args.label_candidates}")
    for flag, value in (("--accel", args.accel), ("--velocity", args.velocity)):
        if not math.isfinite(value) or value <= 0:
            raise InputError(f"{flag} must be a positive number, got {value}")
    check_output_path(args.out, folder=True)
    cfg = _load_config(args.config)
    if args.overrides:
        from transgrasp.core.config import apply_overrides

        cfg = apply_overrides(cfg, args.overrides)
    if args.completion_weights is not None:
        cfg.completion_weights = str(args.completion_weights)
    if args.masks is not None:
        cfg.masks = args.masks
    if cfg.masks == "network" and args.depth == "completed":
        raise InputError("--masks network runs with --depth raw or gt (the completion network takes true masks)")
    if cfg.masks == "network" and (args.liquid or args.label_candidates):
        raise InputError("--masks network is for the success trials, not --liquid or --label-candidates")
    if args.depth == "completed" and not args.liquid:
        from transgrasp.trials.grasping import completer_for

        completer_for(cfg.completion_weights)  # fail before generating any scene when no weights are there
    ensure_output_dir(args.out)
    for name in ("trials.json", "trials_details.json", "liquid.json", "liquid_details.json", "labels.csv"):
        remove_temporaries(args.out, f"{name}.")  # what a killed run was writing
    if args.liquid:
        return _run_liquid(args, cfg)
    if args.label_candidates:
        return _run_labels(args, cfg)
    from transgrasp.trials.campaign import failure_counts, format_table, parse_shard, run_campaign, summarise

    strategies = STRATEGIES if args.strategy == "both" else (args.strategy,)
    shard = parse_shard(args.shard)
    t0 = time.perf_counter()
    loaded: list[bool] = []

    def advance(from_record: bool) -> None:
        loaded.append(from_record)
        bar.advance(task)

    with _progress() as bar:
        task = bar.add_task(f"{args.scenario} / {args.depth} depth", total=len(range(shard[0], args.trials, shard[1])))
        trials, rejected = run_campaign(
            args.trials,
            args.seed,
            args.scenario,
            strategies,
            args.depth,
            cfg,
            shard=shard,
            on_trial=advance,
            keep_first_robot=args.keyframes,
            records=args.out / RECORDS_DIR,
        )
    summary = summarise(trials)
    atomic_save_json(
        args.out / "trials.json",
        {
            "summary": summary,
            "trials": [
                {
                    k: v
                    for k, v in t.to_record().items()
                    if k
                    in (
                        "scene_seed",
                        "object_id",
                        "strategy",
                        "grasp",
                        "success",
                        "failed_stage",
                        "slip_mm",
                        "max_tilt_deg",
                        "spill_margin_m",
                    )
                }
                for t in trials
            ],
        },
    )
    atomic_save_json(
        args.out / "trials_details.json",
        {
            "scenario": args.scenario,
            "depth": args.depth,
            "shard": list(shard),
            "rejected_scenes": [{"scene_seed": sd, "reason": why} for sd, why in rejected],
            "wall_time_s": time.perf_counter() - t0,
            "failures_by_stage": failure_counts(trials),
            "config": to_dict(cfg),
            "trials": [t.to_record() for t in trials],
        },
    )
    header = ["scenario"]
    for s in STRATEGIES:
        if s in summary:
            header += [f"{s} attempts", f"{s} ok", f"{s} %"]
    _table(f"Twin trials ({args.depth} depth)", header, format_table(args.scenario, summary))
    for s, counts in failure_counts(trials).items():
        print(f"  {s} failures by stage: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    if rejected:
        print(f"  {len(rejected)} scene(s) rejected (no stable upright vessel) and replaced by the next seed")
    _say_loaded(sum(loaded), len(loaded), "trials", args.out / RECORDS_DIR)
    if args.keyframes:
        _keyframes(trials, args.out)
    print(f"wrote {args.out / 'trials.json'}")
    return 0


def _say_loaded(n_loaded: int, n: int, what: str, records: Path) -> None:
    if n_loaded:
        print(f"  {n_loaded} of {n} {what} loaded from {records} (finished earlier with these arguments; "
              "delete that folder to run them again)")


def _keyframes(trials: list[Any], out: Path) -> None:
    from transgrasp.sim.render import KeyframeUnavailableError, render_keyframes

    first = next((t for t in trials if t.outcome.robot is not None), None)
    if first is None:
        print("keyframes: the first trial was not executed (nothing to render)")
        return
    try:
        paths = render_keyframes(first.outcome.robot, out / "keyframes", target_id=first.object_id)
    except KeyframeUnavailableError as exc:
        print(f"keyframes skipped: {exc}")
        return
    print(f"keyframes: {', '.join(str(p) for p in paths)}")


def _run_liquid(args: argparse.Namespace, cfg: Any) -> int:
    from transgrasp.core.interrupt import check_stop
    from transgrasp.core.io import atomic_save_json
    from transgrasp.trials.liquid import LIQUID_VESSELS, liquid_trial

    rows, records, details = [], [], []
    for name in LIQUID_VESSELS:
        lt = liquid_trial(
            name,
            args.fill,
            velocity_mps=args.velocity,
            acceleration_mps2=args.accel,
            seed=args.seed,
            cfg=cfg,
            keep_robot=args.keyframes,
        )
        rec = lt.to_record()
        records.append(rec)
        details.append(lt.details())
        margin = "-" if rec["margin_m"] is None else f"{1000 * rec['margin_m']:.1f}"
        a = "> 50" if rec["spill_accel_ms2"] is None else f"{rec['spill_accel_ms2']:.2f}"
        slip = "-" if rec["slip_mm"] is None else f"{rec['slip_mm']:.2f}"
        spilled = "not carried" if rec["spilled"] is None else ("yes" if rec["spilled"] else "no")
        rows.append([name, f"{rec['fill']:.2f}", spilled, margin, a, slip, lt.outcome.evaluation.failed_stage or "-"])
        if lt.outcome.evaluation.failed_stage:
            print(f"{name}: failed at {lt.outcome.evaluation.failed_stage}: {lt.outcome.evaluation.reason}")
        if args.keyframes and lt.outcome.robot is not None:
            from transgrasp.sim.render import KeyframeUnavailableError, render_keyframes

            try:
                render_keyframes(lt.outcome.robot, args.out / f"keyframes_{name}", target_id=1)
            except KeyframeUnavailableError as exc:
                print(f"keyframes skipped: {exc}")
    check_stop()  # trials run while a stop arrived may be off (see transgrasp.core.interrupt): write nothing
    atomic_save_json(args.out / "liquid.json", {"trials": records})
    atomic_save_json(
        args.out / "liquid_details.json",
        {"velocity_mps": args.velocity, "acceleration_mps2": args.accel, "trials": details},
    )
    _table(
        f"Liquid transport: 30 cm at {args.velocity} m/s, {args.accel} m/s^2",
        ["vessel", "fill", "spilled", "margin (mm)", "spill accel (m/s^2)", "slip (mm)", "failed stage"],
        rows,
    )
    print(f"wrote {args.out / 'liquid.json'}")
    return 0


def _run_labels(args: argparse.Namespace, cfg: Any) -> int:
    from transgrasp.grasp.calibration import write_labels
    from transgrasp.trials.labels import label_scenes
    from transgrasp.trials.store import RECORDS_DIR

    loaded: list[bool] = []

    def advance(from_record: bool) -> None:
        loaded.append(from_record)
        bar.advance(task)

    with _progress() as bar:
        task = bar.add_task(f"labelling {args.label_candidates} candidates per scene", total=args.trials)
        rows = label_scenes(args.trials, args.seed, args.scenario, args.label_candidates, args.depth, cfg,
                            records=args.out / RECORDS_DIR, on_scene=advance)
    _say_loaded(sum(loaded), len(loaded), "scenes", args.out / RECORDS_DIR)
    if not rows:
        raise InputError("no candidate could be executed in these scenes; try other seeds")
    write_labels(args.out / "labels.csv", [{k: v for k, v in r.items() if k != "failed_stage"} for r in rows])
    n_ok = sum(int(r["success"]) for r in rows)
    print(f"wrote {args.out / 'labels.csv'}: {len(rows)} executed candidates, {n_ok} successes")
    return 0
