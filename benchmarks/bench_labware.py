"""Labware: time to build a vessel from scratch (all meshes, mass properties, collision pieces).

Run as a script (``python benchmarks/bench_labware.py [--out FILE]``). Figures (median of repeats,
this machine, single process):

* ``build_ms_median``/``build_ms_max``: per catalogue item, a fresh ``make_vessel`` plus glass,
  cavity and 50 %-liquid meshes, ``mass_properties(0.5)`` and ``collision_pieces()`` (the work a
  scene generator does once per vessel); median and worst item.
* ``meshes_ms_median``/``meshes_ms_max``: ``make_vessel`` plus the three meshes only.
* ``mass_properties_new_fill_ms``: ``mass_properties`` at a not-yet-cached fill (new liquid mesh).
* ``mass_properties_cached_ms``: the same fill again (cached liquid mesh).
* ``pieces_max``: most collision pieces of any item (default 20 sectors).
"""

from __future__ import annotations

import statistics
from typing import Any

from _common import parse_out, peak_rss_mb, time_it, write
from transgrasp.labware import catalogue, make_vessel


def _build(name: str) -> int:
    v = make_vessel(name)
    v.glass_mesh()
    v.cavity_mesh()
    v.liquid_mesh(0.5)
    v.mass_properties(0.5)
    return len(v.collision_pieces())


def _meshes(name: str) -> None:
    v = make_vessel(name)
    v.glass_mesh()
    v.cavity_mesh()
    v.liquid_mesh(0.5)


def run() -> dict[str, Any]:
    per_item = {}
    meshes = {}
    pieces = {}
    for name in catalogue():
        per_item[name] = time_it(lambda n=name: _build(n), repeats=5)["median_s"] * 1e3
        meshes[name] = time_it(lambda n=name: _meshes(n), repeats=5)["median_s"] * 1e3
        pieces[name] = _build(name)
    v = make_vessel("beaker_100ml")
    fills = iter(i / 1000.0 for i in range(1, 1000))
    new_fill = time_it(lambda: v.mass_properties(next(fills)), repeats=20)["median_s"] * 1e3
    cached = time_it(lambda: v.mass_properties(0.5), repeats=20)["median_s"] * 1e3
    return {
        "build_ms_median": statistics.median(per_item.values()),
        "build_ms_max": max(per_item.values()),
        "build_ms_per_item": per_item,
        "meshes_ms_median": statistics.median(meshes.values()),
        "meshes_ms_max": max(meshes.values()),
        "mass_properties_new_fill_ms": new_fill,
        "mass_properties_cached_ms": cached,
        "pieces_max": max(pieces.values()),
        "pieces_per_item": pieces,
        "peak_rss_mb": peak_rss_mb(),
    }


def main() -> None:
    write(parse_out("labware"), run())


if __name__ == "__main__":
    main()
