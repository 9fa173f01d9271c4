"""Catalogue of real borosilicate labware sizes and seeded random variation.

Dimensions follow the standard catalogue items (outer diameter x height as sold):
low-form beakers ISO 3819 (50 ml 42x60, 100 ml 50x70, 250 ml 70x95, 500 ml 85x120 mm);
tall-form graduated cylinders ISO 4788 with a (here round) foot; rimless round-bottom
test tubes (13x100, 16x150, 25x150 mm); narrow-neck Erlenmeyer flasks ISO 1773
(50 ml 51x85, 100 ml 64x105, 250 ml 85x145 mm); GL 45 laboratory (reagent) bottles
ISO 4796-1 (100 ml 56x100, 250 ml 70x143 mm); class-A volumetric flasks ISO 1042
(50 ml height 140 mm, 100 ml height 170 mm). Wall and base thicknesses are the typical
1-2.5 mm of laboratory glass, chosen so empty masses match weighed items (a 100 ml
low-form beaker ≈ 45 g). Heights not published (heels, flares, shoulders, feet) are
estimates from the items' drawings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.labware.vessel import Vessel

__all__ = ["VesselSpec", "catalogue", "make_vessel", "vary_dims"]

ML = 1e-6  # m³ per millilitre
MM = 1e-3  # m per millimetre


@dataclass(frozen=True)
class VesselSpec:
    """One catalogue item.

    Attributes:
        name: catalogue key, e.g. ``"beaker_100ml"``.
        kind: vessel kind (see :data:`transgrasp.labware.KINDS`).
        nominal_volume_m3: labelled capacity, m³.
        dims: the kind's dimensions, metres.
        description: the real item it models.
    """

    name: str
    kind: str
    nominal_volume_m3: float
    dims: Mapping[str, float] = field(default_factory=dict)
    description: str = ""


def _mm(**kw: float) -> dict[str, float]:
    return {f"{k}_m": v * MM for k, v in kw.items()}


def _specs() -> list[VesselSpec]:
    beaker: list[tuple[float, ...]] = [
        # (ml, OD, H, wall, base, heel radius, rim flare, spout depth) in mm
        (50, 42, 60, 1.4, 1.8, 4.0, 0.8, 2.5),
        (100, 50, 70, 1.6, 2.0, 5.0, 0.9, 3.0),
        (250, 70, 95, 1.8, 2.4, 6.0, 1.0, 4.0),
        (500, 85, 120, 2.0, 2.6, 7.0, 1.1, 5.0),
    ]
    cylinder: list[tuple[float, ...]] = [
        # (ml, OD, H, wall, inner bottom, foot diameter, foot height)
        (10, 14, 140, 1.1, 8.0, 45, 6.0),
        (25, 18.5, 170, 1.2, 9.0, 55, 6.5),
        (100, 29, 255, 1.4, 10.0, 75, 7.0),
    ]
    tubes = [
        # (ml, OD, length, wall)
        (7, 13, 100, 1.0),
        (18, 16, 150, 1.1),
        (50, 25, 150, 1.5),
    ]
    erlenmeyer = [
        # (ml, base diameter, H, neck OD, neck height, wall, base, heel radius)
        (50, 51, 85, 22, 20, 1.3, 1.6, 6.0),
        (100, 64, 105, 22, 22, 1.4, 1.8, 7.0),
        (250, 85, 145, 34, 28, 1.6, 2.2, 9.0),
    ]
    bottle = [
        # (ml, body diameter, H, shoulder start, neck OD, neck height, wall, neck wall, base, heel radius)
        (100, 56, 100, 62, 46, 18, 2.0, 4.0, 3.0, 6.0),
        (250, 70, 143, 95, 46, 20, 2.3, 4.0, 3.5, 7.0),
    ]
    volumetric = [
        # (ml, bulb diameter, H, flat diameter, neck OD, wall, base)
        (50, 48, 140, 30, 13, 1.2, 1.5),
        (100, 60, 170, 38, 15, 1.3, 1.6),
    ]
    out: list[VesselSpec] = []
    for ml, od, h, w, b, rh, fl, sp in beaker:
        out.append(
            VesselSpec(
                f"beaker_{ml}ml",
                "beaker",
                ml * ML,
                _mm(outer_diameter=od, height=h, wall=w, base=b, heel_radius=rh, rim_flare=fl, spout=sp),
                f"low-form beaker ISO 3819 with spout, {ml} ml, {od}x{h} mm",
            )
        )
    for ml, od, h, w, zi, fd, fh in cylinder:
        out.append(
            VesselSpec(
                f"graduated_cylinder_{ml}ml",
                "graduated_cylinder",
                ml * ML,
                _mm(outer_diameter=od, height=h, wall=w, inner_bottom=zi, foot_diameter=fd, foot_height=fh),
                f"graduated cylinder ISO 4788 tall form, {ml} ml, OD {od} mm, {h} mm, round foot {fd} mm",
            )
        )
    for ml, od, h, w in tubes:
        out.append(
            VesselSpec(
                f"test_tube_{od}x{h}",
                "test_tube",
                ml * ML,
                _mm(outer_diameter=od, height=h, wall=w),
                f"rimless round-bottom test tube {od}x{h} mm, {ml} ml",
            )
        )
    for ml, db, h, dn, hn, w, b, rh in erlenmeyer:
        out.append(
            VesselSpec(
                f"erlenmeyer_{ml}ml",
                "erlenmeyer",
                ml * ML,
                _mm(base_diameter=db, height=h, neck_outer_diameter=dn, neck_height=hn, wall=w, base=b, heel_radius=rh),
                f"narrow-neck Erlenmeyer flask ISO 1773, {ml} ml, {db}x{h} mm",
            )
        )
    for ml, db, h, zs, dn, hn, w, wn, b, rh in bottle:
        out.append(
            VesselSpec(
                f"reagent_bottle_{ml}ml",
                "reagent_bottle",
                ml * ML,
                _mm(
                    body_diameter=db,
                    height=h,
                    shoulder_start=zs,
                    neck_outer_diameter=dn,
                    neck_height=hn,
                    wall=w,
                    neck_wall=wn,
                    base=b,
                    heel_radius=rh,
                ),
                f"GL 45 laboratory bottle ISO 4796-1, {ml} ml, {db}x{h} mm (without cap)",
            )
        )
    for ml, db, h, df, dn, w, b in volumetric:
        out.append(
            VesselSpec(
                f"volumetric_flask_{ml}ml",
                "volumetric_flask",
                ml * ML,
                _mm(bulb_diameter=db, height=h, flat_diameter=df, neck_outer_diameter=dn, wall=w, base=b),
                f"volumetric flask ISO 1042 class A, {ml} ml, height {h} mm",
            )
        )
    return out


def catalogue() -> dict[str, VesselSpec]:
    """All catalogue items by name (a fresh dict)."""
    return {s.name: s for s in _specs()}


_DIAMETER_KEYS = ("diameter", "heel_radius", "rim_flare")
_THICKNESS_KEYS = ("wall_m", "neck_wall_m", "base_m")


def vary_dims(
    dims: Mapping[str, float], rng: np.random.Generator, size_rel: float = 0.03, wall_rel: float = 0.08
) -> dict[str, float]:
    """Randomly varied dimensions: diameters, heights and wall thicknesses each scaled by one factor.

    Args:
        dims: metres.
        rng: numpy Generator (the caller seeds it).
        size_rel: diameters and heights each scale by ``1 + U(-size_rel, size_rel)``.
        wall_rel: wall and base thicknesses scale by ``1 + U(-wall_rel, wall_rel)``.
    """
    f_diam, f_height, f_wall = 1.0 + rng.uniform(-1.0, 1.0, size=3) * np.array([size_rel, size_rel, wall_rel])
    out = {}
    for k, v in dims.items():
        if k == "fill_line_m":
            continue
        if k.endswith(_THICKNESS_KEYS):
            out[k] = v * f_wall
        elif any(key in k for key in _DIAMETER_KEYS):
            out[k] = v * f_diam
        else:
            out[k] = v * f_height
    return out


def make_vessel(name: str | VesselSpec, rng: int | np.random.Generator | None = None) -> Vessel:
    """Build a catalogue vessel, exactly (``rng=None``) or randomly varied (seed or Generator).

    A varied vessel keeps its nominal mark at the same relative height of the cavity, so its
    capacity follows its dimensions as a real item's would (within about ±10 % of nominal).

    Raises:
        InputError: unknown name (the message lists the valid names) or a bad ``rng``.
    """
    if isinstance(name, VesselSpec):
        spec = name
    else:
        cat = catalogue()
        if name not in cat:
            raise InputError(f"unknown labware {name!r}; valid names: {', '.join(sorted(cat))}")
        spec = cat[name]
    base = Vessel(spec.kind, spec.dims, spec.nominal_volume_m3, name=spec.name)
    if rng is None:
        return base
    if isinstance(rng, (bool, np.bool_)) or not isinstance(rng, (int, np.integer, np.random.Generator)):
        raise InputError(f"rng must be None, an integer seed or a numpy Generator, got {type(rng).__name__}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(int(rng))
    dims = vary_dims({k: v for k, v in base.dims.items() if k != "fill_line_m"}, gen)
    varied = Vessel(spec.kind, {**dims, "fill_line_m": dims["height_m"]}, spec.nominal_volume_m3, name=spec.name)
    rel = (base.fill_line_m - base.inner_bottom_m) / (base.height_m - base.inner_bottom_m)
    dims["fill_line_m"] = varied.inner_bottom_m + rel * (varied.height_m - varied.inner_bottom_m)
    return Vessel(spec.kind, dims, spec.nominal_volume_m3, name=spec.name)
