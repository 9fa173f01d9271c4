"""MuJoCo twin: wall time per single-object trial, real-time factor, step cost, settling, scene trials.

Target (issue 5): >= 50x real time for a single-object grasp-lift-hold-transport-place trial on
this machine (ARCHITECTURE.md measured ~90x for one beaker). The trial is the catalogue 100 ml
beaker, half full, centred side grasp, the full plan (30 cm lift, 3 s hold, 20 cm transport,
place, 1.5 s still window) — ~11 s simulated. The real-time factor is simulated / wall seconds
of the whole call (world build, planning, stepping, logging, judging).
"""

from __future__ import annotations

import os
import time

import mujoco
import numpy as np

from _common import parse_out, peak_rss_mb, time_it, write  # benchmarks/ is on sys.path when run as a script
from transgrasp.core.transform import RigidTransform
from transgrasp.sim import settle
from transgrasp.sim.labware_adapter import vessel_body
from transgrasp.sim.trial import run_trial

REPEATS = 5


def _trial() -> tuple[float, float, float]:
    body = vessel_body("beaker_100ml", 1, fill_fraction=0.5)
    grasp = RigidTransform(np.eye(3), [0.0, 0.0, body.com_obj[2]], "grasp", "base")
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_trial([body], 1, grasp, width_m=0.052)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not out.success:
        raise RuntimeError(f"benchmark trial failed: {out.evaluation.reason}")
    return out.sim_time_s, wall, cpu


def _step_cost_us() -> dict[str, float]:
    from transgrasp.sim.robot import MujocoRobot

    body = vessel_body("beaker_100ml", 1, fill_fraction=0.5)
    R = np.column_stack([[0, 0, -1], [0, 1, 0], [1, 0, 0]]).astype(float)
    robot = MujocoRobot([body], initial_tool=RigidTransform(R, [0, 0, body.com_obj[2]], "tool", "base"))
    robot.close_gripper(10.0)
    out = {}
    for label, z in (("held_on_table", body.com_obj[2]), ("held_lifted", 0.3)):
        robot.move_to(RigidTransform(R, [0, 0, z], "tool", "base"), duration_s=1.0)
        t0 = time.perf_counter()
        for _ in range(1000):
            mujoco.mj_step(robot.model, robot.data)
        out[f"{label}_us_per_step"] = (time.perf_counter() - t0) * 1e3
    return out


def main() -> None:
    out = parse_out("sim")
    _trial()  # warm-up (imports, Mitsuba-free)
    sims, walls, cpus = [], [], []
    for _ in range(REPEATS):
        s, w, c = _trial()
        sims.append(s)
        walls.append(w)
        cpus.append(c)
    walls_arr = np.array(walls)
    rtf = float(np.median(np.array(sims) / walls_arr))
    rtf_cpu = float(np.median(np.array(sims) / np.array(cpus)))
    load = os.getloadavg()[0]
    bodies = [
        vessel_body(n, i + 1, fill_fraction=0.3, xy_m=(0.09 * np.cos(i * 1.26), 0.09 * np.sin(i * 1.26)))
        for i, n in enumerate(
            ["beaker_100ml", "erlenmeyer_100ml", "reagent_bottle_100ml", "beaker_250ml", "graduated_cylinder_25ml"]
        )
    ]
    bodies = [
        b.with_pose(
            RigidTransform(
                b.T_world_obj.rotation, b.T_world_obj.translation + np.array([0.0, 0.0, 0.02]), "obj", "world"
            )
        )
        for b in bodies
    ]
    settle_t = time_it(lambda: settle(bodies, seconds=2.0), repeats=3)
    write(
        out,
        {
            "single_trial": {
                "vessel": "beaker_100ml",
                "fill": 0.5,
                "sim_time_s": float(np.median(sims)),
                "wall_s_median": float(np.median(walls_arr)),
                "wall_s_min": float(walls_arr.min()),
                "cpu_s_median": float(np.median(cpus)),
                "real_time_factor": rtf,
                "real_time_factor_cpu_time": rtf_cpu,
                "target_real_time_factor": 50.0,
                "repeats": REPEATS,
                "load_average_1min": load,
            },
            "step_cost": _step_cost_us(),
            "settle_5_vessels_2s": settle_t,
            "peak_rss_mb": peak_rss_mb(),
            "note": (
                "wall times include world build, planning and judging; on a shared machine (load average above the "
                "core count) the CPU-time factor is what one free core gives"
            ),
        },
    )


if __name__ == "__main__":
    main()
