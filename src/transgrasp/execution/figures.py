"""The plan timeline figure: TCP height and travel, speed and acceleration, slosh wave against the rim."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.execution.plan import Plan

__all__ = ["draw_plan_timeline", "plot_plan_timeline"]


def draw_plan_timeline(plan: Plan, axes: Any, dt_s: float = 0.005) -> None:
    """Draw the timeline on 2 or 3 matplotlib axes (the third, if given, shows the slosh check).

    Args:
        plan: the plan; its ``slosh`` (if any) fills the third axis.
        axes: sequence of 2 or 3 ``matplotlib.axes.Axes`` sharing the time axis.
    """
    d = plan.dense(dt_s)
    t = d.times_s
    p0 = d.positions_m[0]
    travel = np.linalg.norm(d.positions_m[:, :2] - p0[:2], axis=1)
    ax0, ax1 = axes[0], axes[1]
    ax0.plot(t, d.positions_m[:, 2], label="TCP height z (m)")
    ax0.plot(t, travel, label="horizontal travel (m)")
    ax0.set_ylabel("m")
    ax1.plot(t, np.linalg.norm(d.velocities_mps, axis=1), label="speed (m/s)")
    ax1.plot(t, np.linalg.norm(d.accelerations_mps2, axis=1), label="|acceleration| (m/s²)", alpha=0.8)
    ax1.set_ylabel("m/s, m/s²")
    for ax in axes:
        for k, seg in enumerate(plan.segments):
            if k % 2 == 0:
                ax.axvspan(seg.t_start_s, seg.t_end_s, color="0.92", lw=0)
    for seg in plan.segments:
        ax0.text(0.5 * (seg.t_start_s + seg.t_end_s), ax0.get_ylim()[1], seg.name, rotation=90, va="top",
                 ha="center", fontsize=7, color="0.35")
    for cmd in plan.gripper_commands:
        ax1.axvline(cmd.time_s, color="tab:red" if cmd.action == "close" else "tab:green", ls="--", lw=0.8)
    ax0.legend(loc="center left", fontsize=7)
    ax1.legend(loc="upper left", fontsize=7)
    if len(axes) > 2:
        ax2 = axes[2]
        if plan.slosh is not None:
            r = plan.slosh.response
            ax2.plot(r.times_s, r.wall_elevation_m * 1e3, label="wall wave (mm)")
            ax2.axhline(plan.slosh.freeboard_m * 1e3, color="tab:red", label="rim (freeboard, mm)")
            ax2.axhline((plan.slosh.freeboard_m - plan.slosh.required_margin_m) * 1e3, color="tab:orange", ls=":",
                        label="rim − margin")
            verdict = "SPILLS" if plan.slosh.spilled else f"margin {plan.slosh.margin_m * 1e3:.1f} mm"
            ax2.set_title(f"slosh: {verdict}; transport a = {plan.transport_acceleration_mps2:.2f} m/s²", fontsize=8)
            ax2.legend(loc="upper left", fontsize=7)
        else:
            ax2.text(0.5, 0.5, "no liquid given: no slosh check", ha="center", va="center", transform=ax2.transAxes)
        ax2.set_ylabel("mm")
    axes[-1].set_xlabel("time (s)")


def plot_plan_timeline(plan: Plan, path: str | Path, dt_s: float = 0.005) -> Path:
    """Write the timeline PNG to ``path`` (atomically) and return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from transgrasp.core.io import atomic_path

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    try:
        draw_plan_timeline(plan, axes, dt_s)
        fig.suptitle(f"plan ({plan.profile}), {plan.duration_s:.2f} s", fontsize=10)
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)
