"""The built-in demo: the most complete chain the package can run on a default.

Stage reached today: build the labware catalogue, print its physical properties and
write a picture of the vessels. It grows into the full pipeline (scene → detection →
completion → grasp → MuJoCo trial → report) as those stages land.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from transgrasp.core.io import atomic_save_json

__all__ = ["DemoResult", "run_demo"]


@dataclass(frozen=True)
class DemoResult:
    out_dir: Path
    files: dict[str, Path]
    summary: dict[str, object]


def run_demo(out_dir: str | Path = "runs/demo", fill: float = 0.5, console: Console | None = None) -> DemoResult:
    """Run the demo into ``out_dir`` and print a one-screen summary."""
    from transgrasp.labware import catalogue, make_vessel, render_catalogue_png

    console = console or Console()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = Table(title=f"TransGrasp labware catalogue (liquid: water at {fill:.0%} of nominal volume)")
    for col in ("vessel", "height mm", "outer Ø mm", "capacity ml", "glass g", "with liquid g", "CoM z mm"):
        if col == "vessel":
            table.add_column(col, no_wrap=True)
        else:
            table.add_column(col, justify="right")
    rows = []
    for name in catalogue():
        v = make_vessel(name)
        mp = v.mass_properties(fill)
        row = {
            "name": name,
            "height_m": v.height_m,
            "outer_diameter_m": 2 * v.max_outer_radius_m,
            "capacity_m3": v.capacity_m3,
            "glass_mass_kg": v.glass_mass_kg,
            "mass_with_liquid_kg": mp.mass_kg,
            "com_height_m": float(mp.com_m[2]),
        }
        rows.append(row)
        table.add_row(
            name,
            f"{v.height_m * 1e3:.0f}",
            f"{2 * v.max_outer_radius_m * 1e3:.1f}",
            f"{v.capacity_m3 * 1e6:.1f}",
            f"{v.glass_mass_kg * 1e3:.1f}",
            f"{mp.mass_kg * 1e3:.1f}",
            f"{mp.com_m[2] * 1e3:.1f}",
        )
    console.print(table)
    picture = out / "labware.png"
    render_catalogue_png(picture, fill=fill)
    summary = {"stage": "labware", "fill": fill, "vessels": rows}
    atomic_save_json(out / "summary.json", summary)
    console.print(f"[bold]wrote[/] {picture} and {out / 'summary.json'}")
    return DemoResult(out, {"labware_png": picture, "summary_json": out / "summary.json"}, summary)
