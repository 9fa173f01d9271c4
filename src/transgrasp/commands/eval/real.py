"""`transgrasp eval real`: the whole pipeline on real RGB-D frames, scored against their truth.

Reads any layout :func:`transgrasp.datasets.real.load_real` knows (Tracebot, ClearGrasp real, a plain RGB-D
folder, or our own synthetic dataset from `transgrasp synth`, to report the same table on held-out synthetic
clutter: raw = the sensor-model depth, true masks = the transparent objects, opaque distractors not true
objects), runs the pipeline on each frame and scores it with :mod:`transgrasp.evaluation.real`: mask IoU
(Hungarian), false positives and fragments; depth RMSE/MAE, normal error and coverage inside the true masks;
grasp status and, for the chosen grasp, its distance from the true axis, the closing direction's angle to
it and its width against the true diameter; the fitted axis and radius against the truth. Writes the JSON
(per frame, totals, settings, resolved config, data source) and optionally a contact sheet PNG.
These frames are for evaluation only: never train or tune a constant on them.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np


class _DepthSources(Sequence[str]):
    """The choices of ``PipelineConfig.depth`` (one place: a new stage choice appears here by itself).

    Read on first use so that building the CLI parser does not import the pipeline.
    """

    _values: tuple[str, ...] | None = None

    def _get(self) -> tuple[str, ...]:
        if self._values is None:
            import typing

            from transgrasp.pipeline import PipelineConfig

            self._values = tuple(typing.get_args(typing.get_type_hints(PipelineConfig)["depth"]))
        return self._values

    def __getitem__(self, i: Any) -> Any:
        return self._get()[i]

    def __len__(self) -> int:
        return len(self._get())

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __contains__(self, value: object) -> bool:
        return value in self._get()


DEPTH_SOURCES = _DepthSources()


def register(sub: Any) -> None:
    p = sub.add_parser(
        "real",
        help="the pipeline on real RGB-D frames (Tracebot, ClearGrasp real, plain folder; or held-out "
             "synthetic scenes) against their truth",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", type=Path, required=True,
                   help="Tracebot root or scene, ClearGrasp real folder, plain RGB-D folder, or a TransGrasp "
                        "synthetic dataset (`transgrasp synth` output) or one of its sample folders")
    p.add_argument("--masks", choices=("given", "network"), default="network",
                   help="true masks ('given') or the detector ('network', default)")
    p.add_argument("--depth-source", choices=DEPTH_SOURCES, default=None, metavar="SOURCE",
                   help="the pipeline's depth stage, one of PipelineConfig.depth's choices: %(choices)s "
                        "(default: PipelineConfig's); 'given' = the true depth where known, raw depth elsewhere")
    p.add_argument("--scene", default=None, help="Tracebot only: one scene (e.g. 001)")
    p.add_argument("--limit", type=int, default=0, help="evaluate at most N frames (0 = all)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a pipeline config value, e.g. --set refine.gates.max_tilt_deg=20")
    p.add_argument("--det-weights", type=Path, default=None, help="detector run/weights (default: shipped)")
    p.add_argument("--depth-weights", type=Path, default=None, help="depth run/weights (default: shipped)")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--sheet", type=Path, default=None, help="contact sheet PNG to write")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys
    import time

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from transgrasp.core.config import apply_overrides, to_dict
    from transgrasp.core.errors import InputError, TransGraspError
    from transgrasp.core.io import atomic_save_json, write_rgb
    from transgrasp.datasets.real import load_real, read_sources_line
    from transgrasp.evaluation.real import score_result, summarize
    from transgrasp.pipeline import Pipeline, PipelineConfig

    console = Console() if sys.stderr.isatty() else Console(width=150, stderr=True)
    if args.limit < 0:
        raise InputError(f"--limit must be >= 0 (0 = all), got {args.limit}")
    frames = load_real(args.data, scene=args.scene)
    if args.limit:
        frames = frames.subset(range(min(args.limit, len(frames))))
    cfg = PipelineConfig()
    cfg.segmentation = "given" if args.masks == "given" else "network"
    if args.depth_source is not None:
        cfg.depth = args.depth_source
    cfg = apply_overrides(cfg, args.overrides)
    for path in (args.out, args.sheet):
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
    with console.status("loading models" if "network" in (cfg.segmentation, cfg.depth) else "starting"):
        pipe = Pipeline.from_pretrained(args.det_weights, args.depth_weights, config=cfg)
    per_frame: list[dict[str, Any]] = []
    thumbs: list[np.ndarray] = []
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
               TextColumn("{task.fields[name]}"))
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("eval real", total=len(frames), name="")
        for i in range(len(frames)):
            bar.update(task, name=frames.names[i])
            t0 = time.perf_counter()
            sample = frames[i]
            load_s = round(time.perf_counter() - t0, 6)
            kwargs: dict[str, Any] = {}
            note = None
            if cfg.segmentation == "given":
                kwargs["instances"] = sample.to_instances()
            if cfg.depth == "given":
                if sample.depth_gt_m is None:
                    note = "no depth truth in this frame: the raw depth was given"
                    kwargs["depth_m"] = sample.frame.depth_m
                else:
                    kwargs["depth_m"] = np.where(sample.depth_gt_m > 0, sample.depth_gt_m, sample.frame.depth_m)
            try:
                result = pipe(sample.frame, **kwargs)
            except TransGraspError as exc:  # one bad frame is a result of the benchmark, not its end
                scores = _error_scores(sample, f"{type(exc).__name__}: {exc}")
                per_frame.append({"name": sample.name, **scores, "timings_s": {"load": load_s}})
                if args.sheet is not None:
                    thumbs.append(_thumbnail(sample, None, scores))
                bar.advance(task)
                continue
            scores = score_result(sample, result)
            entry = {"name": sample.name, **scores, "timings_s": {"load": load_s, **result.timings_s},
                     "notes": ([note] if note else []) + list(result.notes),
                     "truth": [t.to_dict() for t in sample.truths],
                     "support_plane": None if sample.support_plane is None else sample.support_plane.to_dict()}
            if result.chosen is not None:
                entry["chosen"] = {"T_cam_grasp": result.chosen.pose().to_dict(), "width_m": result.chosen.width,
                                   "object_index": result.chosen_object}
            per_frame.append(entry)
            if args.sheet is not None:
                thumbs.append(_thumbnail(sample, result, scores))
            bar.advance(task)
    totals = summarize(per_frame)
    doc = {
        "command": "transgrasp eval real",
        "settings": {"data": str(args.data), "layout": frames.layout, "masks": args.masks,
                     "depth_source": cfg.depth, "scene": args.scene, "limit": args.limit,
                     "overrides": list(args.overrides),
                     "det_weights": None if args.det_weights is None else str(args.det_weights),
                     "depth_weights": None if args.depth_weights is None else str(args.depth_weights)},
        "config": to_dict(cfg),
        "source": {"citation": frames.source, "readme": read_sources_line(Path(args.data)),
                   "use": "evaluation only: never train or tune on these frames"},
        "totals": totals,
        "frames": per_frame,
    }
    atomic_save_json(args.out, _json_safe(doc))
    if args.sheet is not None:
        write_rgb(args.sheet, _sheet(thumbs))
    _print_totals(console, totals, masks=args.masks, depth=cfg.depth)
    console.print(f"wrote {args.out}" + (f" and {args.sheet}" if args.sheet else ""))
    return 0


def _error_scores(sample: Any, message: str) -> dict[str, Any]:
    """The scores of a frame the pipeline failed on: nothing predicted, the error as the reason."""
    from transgrasp.evaluation.real import score_frame

    H, W = sample.frame.shape
    scores = score_frame(true_masks=sample.masks, pred_masks=np.zeros((0, H, W), bool),
                         depth_pred_m=np.zeros((H, W), np.float32), depth_gt_m=None,
                         intrinsics=sample.frame.intrinsics, truths=sample.truths, status="error", reasons=[message])
    return {**scores, "refusal_gates": {}, "objects_skipped": []}


def _json_safe(obj: Any) -> Any:
    """NaN/inf become null (JSON has neither)."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float | np.floating) and not np.isfinite(obj):
        return None
    return obj


def _print_totals(console: Any, totals: dict[str, Any], *, masks: str, depth: str) -> None:
    from rich.table import Table

    def fmt(s: dict[str, Any], scale: float = 1.0, unit: str = "") -> str:
        if not s["n"]:
            return "-"
        return f"{s['median'] * scale:.1f} / {s['p90'] * scale:.1f} / {s['max'] * scale:.1f}{unit}  (n={s['n']})"

    errors = f", {totals['n_error']} pipeline error(s)" if totals["n_error"] else ""
    t = Table(title=f"real frames: masks {masks}, depth {depth} — grasps chosen {totals['grasps_chosen']}{errors}")
    t.add_column("metric")
    t.add_column("median / p90 / max")
    m = totals["masks"]
    t.add_row("mask IoU per true object", fmt(m["iou"], 100, " %"))
    t.add_row("detected / false pos. / fragments", f"{m['n_detected']}/{m['n_true']} / {m['n_false_positives']} / "
                                                   f"{m['n_fragments']}")
    d = totals["depth"]
    t.add_row("depth RMSE", fmt(d["rmse_m"], 1000, " mm"))
    t.add_row("depth MAE", fmt(d["mae_m"], 1000, " mm"))
    t.add_row("normal error (median per frame)", fmt(d["normal_median_deg"], 1, "°"))
    t.add_row("depth coverage", fmt(d["coverage"], 100, " %"))
    g = totals["grasp"]
    t.add_row("grasp centre to true axis", fmt(g["centre_to_axis_m"], 1000, " mm"))
    t.add_row("closing-axis tilt (90° - angle to axis)", fmt(g["closing_axis_tilt_deg"], 1, "°"))
    t.add_row("width - true diameter", fmt(g["width_minus_diameter_m"], 1000, " mm"))
    t.add_row("chosen grasps on no true object", str(totals["grasps_off_true_objects"]))
    f = totals["fits"]
    t.add_row("fitted axis angle error", fmt(f["axis_angle_err_deg"], 1, "°"))
    t.add_row("fitted radius error", fmt(f["radius_err_m"], 1000, " mm"))
    t.add_row("fitted centroid to true axis", fmt(f["centroid_to_axis_m"], 1000, " mm"))
    if totals["refusal_gate_frames"]:
        t.add_row("refusal gates (frames)", ", ".join(f"{k} {v}" for k, v in totals["refusal_gate_frames"].items()))
    console.print(t)


# ------------------------------------------------------------ contact sheet
_CELL = (360, 270)  # thumbnail width, height
_PRED_COLOURS = np.array([(255, 140, 0), (0, 160, 255), (255, 0, 200), (120, 255, 0), (255, 255, 0)], np.float32)


def _project(points: Any, K: Any) -> np.ndarray:
    from transgrasp.geometry import project

    return project(np.asarray(points, np.float64).reshape(-1, 3), K)


def _thumbnail(sample: Any, result: Any | None, scores: dict[str, Any]) -> np.ndarray:
    """One cell: the frame with predicted masks (tinted), true outlines (green), true axis (yellow), the chosen
    grasp's jaws (red) and centre (white), cropped around the objects, its status written under it
    (``result`` None: the pipeline failed on the frame)."""
    from transgrasp.core.io import cv2

    cv = cv2()
    img = sample.frame.rgb.astype(np.float32)
    K = sample.frame.intrinsics
    pred = result.instances.masks if result is not None else np.zeros((0, *sample.frame.shape), bool)
    for k, m in enumerate(pred):
        img[m] = 0.55 * img[m] + 0.45 * _PRED_COLOURS[k % len(_PRED_COLOURS)]
    img = np.ascontiguousarray(img.clip(0, 255).astype(np.uint8))
    pts: list[np.ndarray] = []
    for m in sample.masks:
        contours, _ = cv.findContours(m.astype(np.uint8), cv.RETR_EXTERNAL, cv.CHAIN_APPROX_NONE)
        cv.drawContours(img, contours, -1, (0, 255, 0), 2)
    for tr in sample.truths:
        if tr.axis_cam is None or tr.centre_cam is None or tr.height_m is None:
            continue
        ends = _project([tr.centre_cam - tr.axis_cam * tr.height_m / 2, tr.centre_cam + tr.axis_cam * tr.height_m / 2],
                        K)
        if np.isfinite(ends).all():
            cv.line(img, tuple(round(x) for x in ends[0]), tuple(round(x) for x in ends[1]),
                    (255, 230, 0), 2)
            pts.append(ends)
    g = result.chosen if result is not None else None
    if g is not None:
        t, c = np.asarray(g.translation), np.asarray(g.closing_axis)
        jaws = _project([t - c * g.width / 2, t + c * g.width / 2, t], K)
        if np.isfinite(jaws).all():
            a, b, o = (tuple(round(x) for x in p) for p in jaws)
            cv.line(img, a, b, (255, 0, 0), 2)
            cv.circle(img, a, 6, (255, 0, 0), 2)
            cv.circle(img, b, 6, (255, 0, 0), 2)
            cv.drawMarker(img, o, (255, 255, 255), cv.MARKER_CROSS, 12, 2)
            pts.append(jaws)
    cell = _crop(img, np.concatenate([sample.masks, pred]) if len(pred) or len(sample.masks) else None, pts)
    ious = scores["masks"]["iou_per_true"]
    line1 = f"{sample.name}"
    line2 = f"{scores['status']}" + (f"  IoU {np.mean(ious):.2f}" if ious else "")
    if scores.get("grasp"):
        gs = scores["grasp"]
        line2 += f"  d_axis {gs['centre_to_axis_m'] * 1000:.1f} mm  tilt {gs['closing_axis_tilt_deg']:.0f} deg"
    elif scores["status"] != "ok" and scores["refusal_gates"]:
        line2 += "  " + ", ".join(list(scores["refusal_gates"])[:2])
    elif scores["status"] != "ok" and scores["reasons"]:
        line2 += "  " + scores["reasons"][0][:40]
    strip = np.zeros((34, cell.shape[1], 3), np.uint8)
    for row, text in enumerate((line1, line2)):
        cv.putText(strip, text[:60], (4, 13 + 16 * row), cv.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv.LINE_AA)
    return np.concatenate([cell, strip], axis=0)


def _crop(img: np.ndarray, masks: np.ndarray | None, pts: list[np.ndarray]) -> np.ndarray:
    """``img`` cropped to the masks and points (with a margin, at the cell's aspect) and resized to the cell."""
    from transgrasp.core.io import cv2

    H, W = img.shape[:2]
    xs: list[float] = []
    ys: list[float] = []
    if masks is not None and masks.any():
        rows, cols = np.flatnonzero(masks.any(axis=(0, 2))), np.flatnonzero(masks.any(axis=(0, 1)))
        xs += [cols[0], cols[-1]]
        ys += [rows[0], rows[-1]]
    for p in pts:
        xs += list(p[:, 0])
        ys += list(p[:, 1])
    cw, ch = _CELL
    if xs:
        x0, x1, y0, y1 = max(min(xs), 0), min(max(xs), W - 1), max(min(ys), 0), min(max(ys), H - 1)
        w = max((x1 - x0) * 1.6, (y1 - y0) * 1.6 * cw / ch, W / 4)
        h = w * ch / cw
        if w < W and h < H:  # else the whole frame, letterboxed
            cx = min(max((x0 + x1) / 2, w / 2), W - w / 2)
            cy = min(max((y0 + y1) / 2, h / 2), H - h / 2)
            img = img[int(cy - h / 2): int(cy + h / 2), int(cx - w / 2): int(cx + w / 2)]
    scale = min(cw / img.shape[1], ch / img.shape[0])
    small = cv2().resize(img, (max(int(img.shape[1] * scale), 1), max(int(img.shape[0] * scale), 1)),
                         interpolation=cv2().INTER_AREA)
    cell = np.zeros((ch, cw, 3), np.uint8)
    cell[: small.shape[0], : small.shape[1]] = small
    return cell


def _sheet(thumbs: list[np.ndarray], columns: int = 6) -> np.ndarray:
    if not thumbs:
        return np.zeros((_CELL[1], _CELL[0], 3), np.uint8)
    cols = min(columns, len(thumbs))
    rows = -(-len(thumbs) // cols)
    h, w = thumbs[0].shape[:2]
    sheet = np.full((rows * h, cols * w, 3), 32, np.uint8)
    for k, t in enumerate(thumbs):
        r, c = divmod(k, cols)
        sheet[r * h: (r + 1) * h, c * w: (c + 1) * w] = t
    return sheet
