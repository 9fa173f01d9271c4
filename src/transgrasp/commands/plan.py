"""``transgrasp plan``: a camera-frame grasp → a timed, slosh-checked pick–transport–place plan for the tool."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan",
        help="timed pick-lift-hold-transport-place plan of the tool for one grasp (ruckig, slosh-checked)",
        description=(
            "Turn one grasp (graspnetAPI .npy, camera frame) into a timed Cartesian plan of the tool (TCP, tool z = "
            "approach) in the robot base frame, time-parametrised under velocity/acceleration/jerk limits. "
            "With --vessel/--fill the plan is slosh-checked and the transport slowed to keep the margin. "
            "Writes DIR/plan.json, DIR/trajectory.npz (dense samples for a driver) and DIR/plan_timeline.png."
        ),
    )
    p.add_argument("--grasps", type=Path, required=True, help="grasps .npy, (N, 17) graspnetAPI layout")
    p.add_argument("--index", type=int, default=0, help="row of the grasp to plan (default 0 = best if sorted)")
    p.add_argument("--frame", choices=("cam", "base"), default="cam", help="frame the grasps are in (default cam)")
    mount = p.add_mutually_exclusive_group()
    mount.add_argument("--T-base-cam", type=Path, default=None,
                       help="fixed camera: 4x4 T_base_cam (.npy, .txt, or .json with 'matrix' or a 4x4 list)")
    mount.add_argument("--T-base-ee", type=Path, default=None,
                       help="eye-in-hand: flange pose T_base_ee when the image was taken (hand-eye from --config)")
    p.add_argument("--config", type=Path, default=None,
                   help="execution config YAML (e.g. configs/execution_liquid.yaml); default: built-in defaults")
    p.add_argument("--set", dest="overrides", nargs="*", default=[], metavar="KEY=VALUE",
                   help="config overrides, e.g. limits.max_acceleration_mps2=0.8 plan.transport_m=0.3")
    p.add_argument("--profile", choices=("ruckig", "trapezoid"), default="ruckig", help="time law (default ruckig)")
    p.add_argument("--vessel", default=None, help="catalogue vessel carried (see `transgrasp labware --list`)")
    p.add_argument("--fill", type=float, default=None, help="its fill fraction of the nominal volume")
    p.add_argument("--dt", type=float, default=0.002, help="step of trajectory.npz, s (default 0.002)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=run)


def load_matrix(path: Path) -> np.ndarray:
    """A 4x4 homogeneous matrix from .npy, .txt/.csv (whitespace or commas) or .json (``{"matrix": ...}`` or a list)."""
    from transgrasp.core.io import load_npy

    if not path.is_file():
        raise InputError(f"transform file not found: {path}")
    try:
        if path.suffix == ".npy":
            T = load_npy(path, "transform")
        elif path.suffix == ".json":
            data = json.loads(path.read_text())
            T = data["matrix"] if isinstance(data, dict) else data
        else:
            T = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
        T = np.asarray(T, dtype=float)
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read a 4x4 matrix ({exc}); write 16 numbers, row-major") from exc
    if T.shape != (4, 4):
        raise InputError(f"{path}: expected a 4x4 matrix, got shape {T.shape}")
    return T


def run(args: argparse.Namespace) -> int:
    from transgrasp.core.config import apply_overrides, load_yaml, save_yaml
    from transgrasp.core.grasp import Grasp, GraspGroup
    from transgrasp.core.io import atomic_path, atomic_save_json, check_output_path, ensure_output_dir
    from transgrasp.core.transform import RigidTransform
    from transgrasp.execution import ExecutionConfig, base_grasp, plan_pick_and_place
    from transgrasp.execution.figures import plot_plan_timeline

    check_output_path(args.out, folder=True)
    if not np.isfinite(args.dt) or args.dt <= 0:
        raise InputError(f"--dt must be a positive step in seconds (e.g. 0.002), got {args.dt}")
    cfg = load_yaml(ExecutionConfig, args.config) if args.config else ExecutionConfig()
    cfg = apply_overrides(cfg, args.overrides)
    grasps = GraspGroup.from_npy(args.grasps, frame=args.frame)
    if not 0 <= args.index < len(grasps):
        raise InputError(f"--index {args.index} is out of range: {args.grasps} holds {len(grasps)} grasps")
    grasp = Grasp(grasps.array[args.index], grasps.frame)
    T_base_cam = T_base_ee = None
    if args.T_base_cam is not None:
        T_base_cam = RigidTransform.from_matrix(load_matrix(args.T_base_cam), "cam", "base")
        cfg.hand_eye.mode = "fixed"
    if args.T_base_ee is not None:
        T_base_ee = RigidTransform.from_matrix(load_matrix(args.T_base_ee), "ee", "base")
        cfg.hand_eye.mode = "eye_in_hand"
    T_base_grasp = base_grasp(grasp, cfg.hand_eye, T_base_ee=T_base_ee, T_base_cam=T_base_cam)
    vessel = None
    if args.vessel is not None:
        from transgrasp.labware import make_vessel

        if args.fill is None:
            raise InputError("--vessel needs --fill (fraction of the nominal volume)")
        vessel = make_vessel(args.vessel)
    elif args.fill is not None:
        raise InputError("--fill needs --vessel")
    plan = plan_pick_and_place(T_base_grasp, cfg, profile=args.profile, grasp_depth_m=grasp.depth,
                               vessel=vessel, fill=args.fill)

    ensure_output_dir(args.out)
    result = plan.to_dict()
    result["grasp"] = {"file": str(args.grasps), "index": args.index, "width_m": grasp.width, "score": grasp.score}
    atomic_save_json(args.out / "plan.json", result)
    save_yaml(cfg, args.out / "execution_config.yaml")
    d = plan.dense(args.dt)
    with atomic_path(args.out / "trajectory.npz") as tmp:
        np.savez(tmp, times_s=d.times_s, positions_m=d.positions_m, velocities_mps=d.velocities_mps,
                 accelerations_mps2=d.accelerations_mps2, quaternions_wxyz=d.quaternions_wxyz,
                 segment_index=d.segment_index, segment_names=np.array(d.segment_names))
    plot_plan_timeline(plan, args.out / "plan_timeline.png")

    print(f"plan: {len(plan.segments)} segments, {plan.duration_s:.2f} s ({args.profile})")
    for s in plan.segments:
        end = np.round(s.T_base_tool_end.translation, 3).tolist()
        print(f"  {s.name:<10} t={s.t_start_s:6.2f} s  {s.duration_s:5.2f} s  end TCP {end}")
    if plan.slosh is not None:
        verdict = "SPILLS" if plan.slosh.spilled else "no spill"
        print(f"slosh: {verdict}, margin {plan.slosh.margin_m * 1e3:.1f} mm "
              f"(wave {plan.slosh.max_elevation_m * 1e3:.1f} mm, freeboard {plan.slosh.freeboard_m * 1e3:.1f} mm)")
    for note in plan.notes:
        print(f"note: {note}")
    print(f"wrote {args.out}/plan.json, trajectory.npz, plan_timeline.png")
    return 0
