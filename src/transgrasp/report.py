"""The one-page report of a pipeline run: PNG (and an HTML page embedding it with the JSON).

Panels: RGB with masks and edges; raw vs completed depth and their difference (or the
error against ground truth when given); the object clouds re-projected with the top-k
grasps drawn as gripper outlines coloured by S_final (the chosen one in red); a bar
chart of the chosen grasp's score components; a text summary; the plan timeline with
the slosh margin; and, in the demo, keyframes of the simulated trial.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.grasp import Grasp
from transgrasp.core.io import atomic_path, atomic_write_text
from transgrasp.geometry import project
from transgrasp.pipeline import PipelineResult

__all__ = ["gripper_outline_cam", "write_report", "write_report_html"]

_COMPONENTS = ("raw", "radial", "angle", "centroid", "anti", "q", "final")


def gripper_outline_cam(
    rotation: np.ndarray, translation: np.ndarray, width_m: float, depth_m: float, finger_length_m: float = 0.06
) -> np.ndarray:
    """Polyline (K, 3) of a parallel-jaw gripper in the plane of approach and closing axis.

    In the grasp frame (x approach, y closing): two fingers from ``x = depth - finger_length``
    to the tips at ``x = depth``, at ``y = ±width/2``, joined by the palm, with a stem behind it.
    """
    half = width_m / 2.0
    x0 = depth_m - finger_length_m
    local = np.array(
        [
            [depth_m, -half, 0],
            [x0, -half, 0],
            [x0, half, 0],
            [depth_m, half, 0],
            [x0, half, 0],
            [x0, 0, 0],
            [x0 - 0.04, 0, 0],
        ]
    )
    return local @ np.asarray(rotation).T + np.asarray(translation)


def _overlay(rgb: np.ndarray, masks: np.ndarray, edge: np.ndarray) -> np.ndarray:
    import matplotlib

    out = rgb.astype(np.float64) / 255.0
    cmap = matplotlib.colormaps["tab10"]
    for i, m in enumerate(masks):
        colour = np.array(cmap(i % 10)[:3])
        out[m] = 0.55 * out[m] + 0.45 * colour
    e = np.clip(edge, 0, 1)[..., None]
    return np.clip(out * (1 - e) + e * np.array([1.0, 1.0, 0.0]), 0, 1)


def write_report(
    result: PipelineResult,
    path: str | Path,
    *,
    depth_gt_m: np.ndarray | None = None,
    keyframes: Sequence[tuple[str, np.ndarray]] = (),
    title: str = "TransGrasp",
    top_k: int = 10,
) -> Path:
    """Write the report PNG for ``result`` to ``path`` (atomically) and return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.gridspec import GridSpec

    frame = result.frame
    inst = result.instances
    K = frame.intrinsics
    has_plan = result.plan is not None
    heights = [4.4, 4.4] + ([3.0] if has_plan else []) + ([2.8] if keyframes else [])
    fig = plt.figure(figsize=(18, sum(heights) + 0.8), dpi=80)
    gs = GridSpec(len(heights), 3, figure=fig, height_ratios=heights, hspace=0.28, wspace=0.15)
    status = "OK" if result.status == "ok" else "REFUSED"
    timing = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in result.timings_s.items())
    fig.suptitle(
        f"{title} — {status}\n{timing}",
        fontsize=15,
        color="darkgreen" if result.status == "ok" else "darkred",
        y=0.995,
    )

    ax = fig.add_subplot(gs[0, 0])
    ax.imshow(_overlay(frame.rgb, inst.masks, inst.edge_map))
    for i in range(len(inst)):
        x1, y1, _, _ = inst.boxes[i]
        ax.text(
            x1,
            max(y1 - 3, 8),
            f"#{i + 1} {inst.scores[i]:.2f}",
            color="white",
            fontsize=10,
            bbox={"facecolor": "black", "alpha": 0.5, "pad": 1},
        )
    ax.set_title(f"RGB, {len(inst)} instance(s), edges in yellow")
    ax.axis("off")

    valid = frame.depth_m[frame.depth_m > 0]
    vmin, vmax = np.percentile(valid, [2, 98]) if valid.size else (0.0, 1.0)
    for col, (img, name) in enumerate(
        (
            (frame.depth_m, "raw depth (m), black = missing"),
            (result.depth_completed_m, f"completed depth ({result.depth_source})"),
        ),
        1,
    ):
        ax = fig.add_subplot(gs[0, col])
        shown = np.ma.masked_where(img <= 0, img)
        cmap = matplotlib.colormaps["turbo"].with_extremes(bad="black")
        im = ax.imshow(shown, cmap=cmap, vmin=vmin, vmax=vmax)
        fig.colorbar(im, ax=ax, fraction=0.035)
        if col == 2 and result.depth_source_map is not None:
            # which pixels came from where: the object models' pixels outlined in white, the shares in the title
            src = result.depth_source_map
            if (src == 2).any():
                ax.contour(src == 2, levels=[0.5], colors="white", linewidths=0.8)
            share = result.to_json().get("depth_source_share") or {}
            name += "\nin masks: " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in share.items() if v > 0)
        ax.set_title(name)
        ax.axis("off")

    ax = fig.add_subplot(gs[1, 0])
    if depth_gt_m is not None:
        diff = np.where(
            (depth_gt_m > 0) & (result.depth_completed_m > 0), result.depth_completed_m - depth_gt_m, np.nan
        )
        label = "completed − ground truth (mm)"
    else:
        diff = np.where(frame.depth_m > 0, result.depth_completed_m - frame.depth_m, np.nan)
        label = "completed − raw (mm): what completion changed"
    im = ax.imshow(diff * 1e3, cmap="coolwarm", vmin=-30, vmax=30)
    fig.colorbar(im, ax=ax, fraction=0.035)
    ax.set_title(label)
    ax.axis("off")

    ax = fig.add_subplot(gs[1, 1])
    ax.imshow(frame.rgb, alpha=0.35)
    for obj in result.objects:
        if obj.cloud is not None:
            uv = project(obj.cloud.points[:: max(1, len(obj.cloud) // 3000)], K)
            ax.scatter(uv[:, 0], uv[:, 1], s=1, c="tab:blue", alpha=0.4)
        if obj.geometry is not None:
            g = obj.geometry
            ends = project(np.stack([g.centroid - g.axis * g.height / 2, g.centroid + g.axis * g.height / 2]), K)
            ax.plot(ends[:, 0], ends[:, 1], "--", color="black", lw=1)
            c = project(g.centroid[None], K)[0]
            ax.plot(c[0], c[1], "k+", ms=12, mew=2)
    cmap = matplotlib.colormaps["viridis"]
    drawn = 0
    for obj in result.objects:
        if obj.scored is None:
            continue
        finals = obj.scored.components["final"]
        for rank, i in enumerate(obj.scored.order[:top_k]):
            gr = obj.scored.grasps[int(i)]
            assert isinstance(gr, Grasp)  # integer index -> one grasp
            poly = project(gripper_outline_cam(gr.rotation, gr.translation, gr.width, gr.depth), K)
            chosen = result.chosen_object == obj.index and rank == 0
            ax.plot(
                poly[:, 0],
                poly[:, 1],
                color="red" if chosen else cmap(float(finals[i])),
                lw=3.0 if chosen else 1.2,
                zorder=5 if chosen else 3,
            )
            drawn += 1
    ax.set_xlim(0, K.width - 1)
    ax.set_ylim(K.height - 1, 0)
    ax.set_title(f"object clouds, axes (dashed), centroids (+), top-{top_k} grasps by S_final (red: chosen)")
    ax.axis("off")

    ax = fig.add_subplot(gs[1, 2])
    if result.chosen is not None and result.chosen_object is not None:
        sc = result.objects[result.chosen_object].scored
        assert sc is not None
        i = int(sc.order[0])
        vals = [float(np.nan_to_num(sc.components[c][i])) for c in _COMPONENTS]
        bars = ax.bar(_COMPONENTS, vals, color=["tab:gray"] * 6 + ["tab:red"])
        for b, v in zip(bars, vals, strict=True):
            ax.text(b.get_x() + b.get_width() / 2, v + 0.02, f"{v:.2f}", ha="center", fontsize=10)
        ax.set_ylim(0, 1.15)
        tilt = sc.components.get("tilt_deg", np.full(len(sc), np.nan))[i]
        off = sc.components.get("axial_offset_m", np.full(len(sc), np.nan))[i]
        ax.set_title(f"chosen grasp on #{result.chosen_object + 1}: tilt {tilt:.1f}°, axial offset {off * 1e3:.1f} mm")
    else:
        ax.axis("off")
        text = "REFUSED\n\n" + "\n".join(f"• {r}" for r in result.reasons)
        ax.text(0.02, 0.98, text, va="top", ha="left", fontsize=12, wrap=True, transform=ax.transAxes, color="darkred")

    row = 2
    if result.plan is not None:
        from transgrasp.execution.figures import draw_plan_timeline

        sub = gs[row, :].subgridspec(1, 3, wspace=0.25)
        axes = [fig.add_subplot(sub[0, j]) for j in range(3)]
        draw_plan_timeline(result.plan, axes)
        row += 1
    if keyframes:
        sub = gs[row, :].subgridspec(1, len(keyframes), wspace=0.05)
        for j, (name, img) in enumerate(keyframes):
            a = fig.add_subplot(sub[0, j])
            a.imshow(img)
            a.set_title(name)
            a.axis("off")
    path = Path(path)
    fig.subplots_adjust(top=1 - 0.9 / (sum(heights) + 0.8), bottom=0.02, left=0.02, right=0.98)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    plt.close(fig)
    return path


def write_report_html(
    png_path: str | Path, result_json: dict[str, Any], path: str | Path, title: str = "TransGrasp"
) -> Path:
    """An HTML page that embeds the report PNG and the result JSON (self-contained, one file)."""
    png = base64.b64encode(Path(png_path).read_bytes()).decode("ascii")
    body = html.escape(json.dumps(result_json, indent=2))
    page = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        "<style>body{font-family:sans-serif;margin:1em}img{max-width:100%}pre{background:#f4f4f4;padding:1em}</style>"
        f"</head><body><h1>{html.escape(title)}: {html.escape(str(result_json.get('status')))}</h1>"
        f"<img alt='report' src='data:image/png;base64,{png}'><h2>result.json</h2><pre>{body}</pre></body></html>\n"
    )
    atomic_write_text(path, page)
    return Path(path)
