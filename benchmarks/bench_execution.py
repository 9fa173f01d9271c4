"""Execution: planning time of a full pick–transport–place plan, dense sampling, and slosh evaluation (ms).

Run as a script (``python benchmarks/bench_execution.py [--out FILE]``); its directory is on
``sys.path`` then, so ``_common`` imports directly. Single-threaded work (numpy/scipy on small arrays).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from _common import parse_out, peak_rss_mb, time_it, write
from transgrasp.core.transform import RigidTransform
from transgrasp.execution import (
    ExecutionConfig,
    LiquidSpec,
    MotionLimits,
    PlanConfig,
    check_spill,
    max_safe_acceleration,
    plan_pick_and_place,
)

T_GRASP = RigidTransform(np.eye(3), [0.5, 0.0, 0.05], "grasp", "base")
BOTTLE_HALF = LiquidSpec(radius_m=0.026, fill_height_m=0.0237, freeboard_m=0.0733)  # labware reagent_bottle_100ml, 50%


def _ms(stats: dict[str, float]) -> float:
    return round(stats["median_s"] * 1e3, 3)


def run() -> dict[str, Any]:
    cfg = ExecutionConfig(plan=PlanConfig(transport_m=0.30))
    results: dict[str, Any] = {}
    results["plan_ruckig_ms"] = _ms(time_it(lambda: plan_pick_and_place(T_GRASP, cfg), repeats=20))
    results["plan_trapezoid_ms"] = _ms(time_it(lambda: plan_pick_and_place(T_GRASP, cfg, profile="trapezoid"),
                                               repeats=20))
    plan = plan_pick_and_place(T_GRASP, cfg)
    results["plan_duration_s"] = round(plan.duration_s, 3)
    samples = plan.dense(0.002)
    results["dense_2ms_samples"] = len(samples.times_s)
    results["dense_2ms_ms"] = _ms(time_it(lambda: plan.dense(0.002), repeats=20))
    results["plan_with_slosh_check_ms"] = _ms(
        time_it(lambda: plan_pick_and_place(T_GRASP, cfg, liquid=BOTTLE_HALF), repeats=10)
    )
    n = len(samples.times_s)
    acc = samples.accelerations_mps2
    results["slosh_check_full_plan_ms"] = _ms(time_it(
        lambda: check_spill(samples.times_s, acc, 0.026, 0.0237, 0.0733, settle_s=2.0), repeats=20))
    results["slosh_check_samples"] = n + 1000
    results["max_safe_acceleration_ms"] = _ms(time_it(
        lambda: max_safe_acceleration(0.0234, 0.0525, 0.0155, margin_m=0.005), repeats=5))
    # a request the liquid cannot take: 5 m/s^2 with a 90%-full 100 ml beaker, lowered by the planner
    fast = ExecutionConfig(limits=MotionLimits(max_acceleration_mps2=5.0, max_jerk_mps3=50.0),
                           plan=PlanConfig(transport_m=0.30))
    beaker_full = LiquidSpec(0.0234, 0.0525, 0.0155)
    results["plan_with_acceleration_limiting_ms"] = _ms(
        time_it(lambda: plan_pick_and_place(T_GRASP, fast, liquid=beaker_full), repeats=5)
    )
    limited = plan_pick_and_place(T_GRASP, fast, liquid=beaker_full)
    results["limited_transport_acceleration_mps2"] = round(limited.transport_acceleration_mps2, 3)
    results["limited_margin_mm"] = round(limited.slosh.margin_m * 1e3, 2)
    results["peak_rss_mb"] = round(peak_rss_mb(), 1)
    return results


def main() -> None:
    out = parse_out("execution")
    write(out, run())


if __name__ == "__main__":
    main()
