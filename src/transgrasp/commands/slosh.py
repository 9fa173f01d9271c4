"""``transgrasp slosh``: will this vessel spill on this transport? (first-mode slosh model of transgrasp.execution)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

PAPER_VESSELS = ("erlenmeyer_50ml", "reagent_bottle_100ml")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "slosh",
        help="liquid spill check of a straight transport (margin, max safe and spilling accelerations)",
        description=(
            "Simulate the first slosh mode of catalogue vessels carried upright along a straight rest-to-rest "
            "transport and print the wall wave against the rim. Defaults reproduce the paper's liquid test: "
            "50 ml Erlenmeyer and 100 ml bottle at 50% fill, 0.30 m at 0.5 m/s and 1.0 m/s^2."
        ),
    )
    p.add_argument("--vessel", nargs="+", default=list(PAPER_VESSELS), metavar="NAME",
                   help="catalogue names (see `transgrasp labware --list`); default: %(default)s")
    p.add_argument("--fill", type=float, nargs="+", default=[0.5], help="fill fractions of the nominal volume")
    p.add_argument("--distance", type=float, default=0.30, help="transport distance, m (default 0.30)")
    p.add_argument("--velocity", type=float, default=0.5, help="speed limit, m/s (default 0.5)")
    p.add_argument("--accel", type=float, default=1.0, help="acceleration limit, m/s^2 (default 1.0)")
    p.add_argument("--jerk", type=float, default=None,
                   help="jerk limit, m/s^3 (default: accel / 0.1 s, i.e. 10 m/s^3 at 1 m/s^2)")
    p.add_argument("--profile", choices=("ruckig", "trapezoid"), default="ruckig", help="time law of the transport")
    p.add_argument("--damping", type=float, default=0.03, help="first-mode damping ratio (default 0.03)")
    p.add_argument("--margin", type=float, default=0.005, help="margin below the rim to keep, m (default 0.005)")
    p.add_argument("--json", type=Path, default=None, help="also write the rows to this JSON file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from transgrasp.core.errors import InputError
    from transgrasp.core.io import atomic_save_json, check_output_path
    from transgrasp.execution.slosh import (
        max_safe_acceleration,
        slosh_natural_frequency,
        spill_acceleration,
        transport_slosh,
        vessel_slosh_geometry,
    )
    from transgrasp.labware import make_vessel

    if args.json is not None:
        check_output_path(args.json, flag="--json")
    if not math.isfinite(args.distance) or args.distance <= 0:
        raise InputError(f"--distance must be a positive transport length in metres, got {args.distance}")
    kw = dict(distance_m=args.distance, max_velocity_mps=args.velocity, max_jerk_mps3=args.jerk,
              profile=args.profile, damping_ratio=args.damping)
    rows = []
    for name in args.vessel:
        vessel = make_vessel(name)
        for fill in args.fill:
            radius, depth, freeboard = vessel_slosh_geometry(vessel, fill)
            check = transport_slosh(radius, depth, freeboard, args.accel, **kw)
            safe = max_safe_acceleration(radius, depth, freeboard, margin_m=args.margin, **kw) \
                if freeboard >= args.margin else 0.0
            spill = spill_acceleration(radius, depth, freeboard, **kw)
            rows.append({
                "vessel": name, "fill": fill, "radius_m": radius, "depth_m": depth, "freeboard_m": freeboard,
                "f_hz": slosh_natural_frequency(radius, depth) / (2 * math.pi),
                "max_elevation_m": check.max_elevation_m, "margin_m": check.margin_m, "spilled": check.spilled,
                "max_safe_accel_ms2": safe, "spill_accel_ms2": None if math.isinf(spill) else spill,
            })
    table = Table(
        title=f"slosh: {args.distance:.2f} m at {args.velocity} m/s, {args.accel} m/s^2 ({args.profile})",
        caption=(f"R surface radius, h depth, free = rim - surface, wave = highest wall elevation (lengths mm); "
                 f"f1 Hz; a_safe keeps {args.margin * 1e3:.0f} mm, a_spill spills (m/s^2; '-' = none up to 50)"),
    )
    for col in ("vessel", "fill", "R", "h", "free", "f1", "wave", "margin", "spill", "a_safe", "a_spill"):
        table.add_column(col, no_wrap=True)
    for r in rows:
        table.add_row(
            r["vessel"], f"{r['fill']:.2f}", f"{r['radius_m'] * 1e3:.1f}", f"{r['depth_m'] * 1e3:.1f}",
            f"{r['freeboard_m'] * 1e3:.1f}", f"{r['f_hz']:.2f}", f"{r['max_elevation_m'] * 1e3:.1f}",
            f"{r['margin_m'] * 1e3:.1f}", "yes" if r["spilled"] else "no", f"{r['max_safe_accel_ms2']:.2f}",
            "-" if r["spill_accel_ms2"] is None else f"{r['spill_accel_ms2']:.2f}",
        )
    console = Console()
    console.width = max(console.width, 110)
    console.print(table)
    if args.json is not None:
        atomic_save_json(args.json, {"config": {k: v for k, v in vars(args).items() if k not in ("func", "json")},
                                     "rows": rows})
    return 0
