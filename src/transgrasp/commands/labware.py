"""``transgrasp labware``: list the labware catalogue or draw it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from transgrasp.core.errors import InputError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "labware",
        help="list the parametric labware catalogue (volumes, masses, CoM) or render it to a PNG",
        description=(
            "Parametric borosilicate labware. --list prints every catalogue item with its height, outer "
            "diameter, capacity (to the nominal mark), empty and full mass and the centre-of-mass height "
            "empty / half / full (water). --render draws all vessels as sections with liquid."
        ),
    )
    p.add_argument("--list", action="store_true", help="print the catalogue as a table")
    p.add_argument("--render", type=Path, metavar="OUT.png", help="write a picture of the vessels")
    p.add_argument("--fill", type=float, default=0.5, help="fill fraction of capacity drawn by --render (0..1)")
    p.add_argument(
        "--density", type=float, default=1000.0, help="liquid density in kg/m3 for the table's full mass (water 1000)"
    )
    p.set_defaults(func=run)


def catalogue_rows(liquid_density_kg_m3: float = 1000.0) -> list[dict[str, Any]]:
    """One row per catalogue item with the table's physical properties (SI units)."""
    from transgrasp.labware import catalogue, make_vessel

    rows = []
    for name in catalogue():
        v = make_vessel(name)
        com = [v.mass_properties(f, liquid_density_kg_m3).com_m[2] for f in (0.0, 0.5, 1.0)]
        rows.append(
            {
                "name": name,
                "kind": v.kind,
                "height_m": v.height_m,
                "outer_diameter_m": 2 * v.max_outer_radius_m,
                "capacity_m3": v.capacity_m3,
                "brim_volume_m3": v.brim_volume_m3,
                "empty_mass_kg": v.glass_mass_kg,
                "full_mass_kg": v.mass_properties(1.0, liquid_density_kg_m3).mass_kg,
                "com_empty_m": com[0],
                "com_half_m": com[1],
                "com_full_m": com[2],
            }
        )
    return rows


def run(args: argparse.Namespace) -> int:
    if not args.list and args.render is None:
        raise InputError("nothing to do: pass --list and/or --render OUT.png")
    if args.render is not None:
        from transgrasp.core.io import check_output_path

        check_output_path(args.render, flag="--render")  # before drawing
    if args.list:
        from rich.console import Console
        from rich.table import Table

        table = Table(title="TransGrasp labware catalogue (borosilicate 2230 kg/m³, water)")
        for col in (
            "name",
            "kind",
            "height mm",
            "outer Ø mm",
            "capacity ml",
            "brim ml",
            "empty g",
            "full g",
            "CoM empty mm",
            "CoM half mm",
            "CoM full mm",
        ):
            text = col in ("name", "kind")
            table.add_column(
                col, justify="left" if text else "right", no_wrap=True, min_width=24 if col == "name" else None
            )
        for r in catalogue_rows(args.density):
            table.add_row(
                r["name"],
                r["kind"],
                f"{r['height_m'] * 1e3:.0f}",
                f"{r['outer_diameter_m'] * 1e3:.1f}",
                f"{r['capacity_m3'] * 1e6:.1f}",
                f"{r['brim_volume_m3'] * 1e6:.0f}",
                f"{r['empty_mass_kg'] * 1e3:.1f}",
                f"{r['full_mass_kg'] * 1e3:.1f}",
                f"{r['com_empty_m'] * 1e3:.1f}",
                f"{r['com_half_m'] * 1e3:.1f}",
                f"{r['com_full_m'] * 1e3:.1f}",
            )
        console = Console()
        console.width = max(console.width, 160)  # keep the table unwrapped when piped
        console.print(table)
    if args.render is not None:
        from transgrasp.labware import render_catalogue_png

        out = render_catalogue_png(args.render, fill=args.fill)
        print(f"wrote {out}")
    return 0
