"""Labware: geometry, volumes, masses and centres of mass against hand-computed values."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from transgrasp.core.errors import InputError
from transgrasp.labware import BOROSILICATE_DENSITY_KG_M3, KINDS, Vessel, catalogue, make_vessel

RHO_G = BOROSILICATE_DENSITY_KG_M3


def _cylinder_dims() -> dict[str, float]:
    # A graduated cylinder is all cylinders: foot disc + solid plug + tube, so every number is by hand.
    return {
        "outer_diameter_m": 0.030,
        "height_m": 0.200,
        "wall_m": 0.0015,
        "inner_bottom_m": 0.010,
        "foot_diameter_m": 0.070,
        "foot_height_m": 0.006,
    }


def _cylinder_by_hand() -> dict[str, float]:
    R, H, t, zi, Rf, hf = 0.015, 0.200, 0.0015, 0.010, 0.035, 0.006
    r = R - t
    # (volume, z-centroid, Izz/m factor, Ixx-about-own-centre/m) per part
    parts = [
        (np.pi * Rf**2 * hf, hf / 2, Rf**2 / 2, (3 * Rf**2 + hf**2) / 12),
        (np.pi * R**2 * (zi - hf), (hf + zi) / 2, R**2 / 2, (3 * R**2 + (zi - hf) ** 2) / 12),
        (np.pi * (R**2 - r**2) * (H - zi), (zi + H) / 2, (R**2 + r**2) / 2, (3 * (R**2 + r**2) + (H - zi) ** 2) / 12),
    ]
    vol = sum(p[0] for p in parts)
    zc = sum(p[0] * p[1] for p in parts) / vol
    izz = sum(RHO_G * p[0] * p[2] for p in parts)
    ixx = sum(RHO_G * p[0] * (p[3] + (p[1] - zc) ** 2) for p in parts)
    return {"volume": vol, "mass": RHO_G * vol, "zc": zc, "izz": izz, "ixx": ixx, "r_in": r, "zi": zi}


def test_cylinder_shell_volume_mass_inertia_by_hand() -> None:
    v = Vessel("graduated_cylinder", _cylinder_dims(), 100e-6, name="hand")
    hand = _cylinder_by_hand()
    mp = v.mass_properties(0.0)
    assert v.glass_volume_m3 == pytest.approx(hand["volume"], rel=1e-6)
    assert mp.mass_kg == pytest.approx(hand["mass"], rel=1e-6)
    assert mp.com_m[2] == pytest.approx(hand["zc"], abs=1e-6)
    assert np.allclose(mp.com_m[:2], 0.0, atol=1e-9)
    # The 64-gon mesh keeps each slice's area exactly; second moments differ from the circle by < 0.1 %.
    assert mp.inertia_kg_m2[2, 2] == pytest.approx(hand["izz"], rel=2e-3)
    assert mp.inertia_kg_m2[0, 0] == pytest.approx(hand["ixx"], rel=2e-3)
    assert mp.inertia_kg_m2[1, 1] == pytest.approx(hand["ixx"], rel=2e-3)


def test_cylinder_liquid_by_hand() -> None:
    v = Vessel("graduated_cylinder", _cylinder_dims(), 100e-6)
    hand = _cylinder_by_hand()
    area = np.pi * hand["r_in"] ** 2
    assert v.capacity_m3 == pytest.approx(100e-6, rel=1e-9)
    assert v.fill_line_m == pytest.approx(hand["zi"] + 100e-6 / area, abs=1e-9)
    h = v.liquid_height_m(0.4)
    assert h == pytest.approx(hand["zi"] + 40e-6 / area, abs=1e-9)
    m_liq = 40e-6 * 1000.0
    z_liq = (hand["zi"] + h) / 2
    mp = v.mass_properties(0.4, liquid_density_kg_m3=1000.0)
    assert mp.liquid_mass_kg == pytest.approx(m_liq, rel=1e-6)
    assert mp.mass_kg == pytest.approx(hand["mass"] + m_liq, rel=1e-6)
    assert mp.com_m[2] == pytest.approx((hand["mass"] * hand["zc"] + m_liq * z_liq) / (hand["mass"] + m_liq), abs=1e-6)
    izz_liq = m_liq * hand["r_in"] ** 2 / 2
    assert mp.inertia_kg_m2[2, 2] == pytest.approx(hand["izz"] + izz_liq, rel=2e-3)


def test_beaker_100ml_capacity_mass_against_catalogue_numbers() -> None:
    v = make_vessel("beaker_100ml")
    assert abs(v.capacity_m3 - 100e-6) <= 0.10 * 100e-6
    assert 0.040 <= v.glass_mass_kg <= 0.070
    # Hand estimate from 50 x 70 mm, 1.6 mm wall, 2.0 mm base: shell 2π(R - t/2)t(H - tb) + base πR²tb.
    R, H, t, tb = 0.025, 0.070, 0.0016, 0.002
    shell = 2 * np.pi * (R - t / 2) * t * (H - tb) + np.pi * R**2 * tb
    assert v.glass_mass_kg == pytest.approx(shell * RHO_G, rel=0.05)
    # Brim-full: a 23.4 mm cylinder over 68 mm (heel loss and rim flare nearly cancel).
    assert v.brim_volume_m3 == pytest.approx(np.pi * 0.0234**2 * 0.068, rel=0.02)
    assert v.fill_line_m < v.rim_height_m and v.spill_margin_m(1.0) > 0.005


def test_com_height_falls_then_rises_with_fill() -> None:
    v = make_vessel("beaker_100ml")
    fills = np.linspace(0.0, 1.0, 21)
    z = np.array([v.mass_properties(f).com_m[2] for f in fills])
    assert z[10] < z[0]  # half full sits lower than empty
    assert z[20] > z[10]  # and rises again toward full
    k = int(np.argmin(z))
    assert 0 < k < 20
    assert np.all(np.diff(z[: k + 1]) < 0) and np.all(np.diff(z[k:]) > 0)  # one minimum, no wiggles
    # Classic result: the combined CoM is lowest exactly when it lies on the liquid surface.
    res = minimize_scalar(
        lambda f: v.mass_properties(f).com_m[2], bounds=(0.05, 0.95), method="bounded", options={"xatol": 1e-5}
    )
    assert v.mass_properties(res.x).com_m[2] == pytest.approx(v.liquid_height_m(res.x), abs=2e-4)


@pytest.mark.parametrize("name", sorted(catalogue()))
def test_catalogue_meshes_watertight_and_match_pappus(name: str) -> None:
    v = make_vessel(name)
    glass, cavity, liquid = v.glass_mesh(), v.cavity_mesh(), v.liquid_mesh(0.6)
    for m in (glass, cavity, liquid):
        assert m.is_watertight and m.is_volume and m.volume > 0
    # Pappus: volume of revolution = 2π · area · centroid radius of the meridional polygon (shoelace).
    sec = v.glass_section
    x, y = sec[:, 0], sec[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2
    r_bar = ((x + xn) * cross).sum() / (6 * area)
    lip = "spout_m" in v.dims  # a beaker's lip moves wall vertices out: volumes change slightly
    assert glass.volume == pytest.approx(2 * np.pi * area * r_bar, rel=5e-3 if lip else 1e-6)
    assert liquid.volume == pytest.approx(0.6 * v.capacity_m3, rel=1e-6)
    assert cavity.volume == pytest.approx(v.brim_volume_m3, rel=5e-3 if lip else 1e-6)
    assert v.capacity_m3 == pytest.approx(v.nominal_volume_m3, rel=1e-9)
    lo, hi = glass.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-12) and hi[2] == pytest.approx(v.height_m)
    assert abs(glass.center_mass[1]) < (5e-6 if lip else 1e-7) and abs(glass.center_mass[0]) < (2e-4 if lip else 1e-7)
    mp = v.mass_properties(0.3)
    assert np.allclose(mp.inertia_kg_m2, mp.inertia_kg_m2.T) and np.all(np.linalg.eigvalsh(mp.inertia_kg_m2) > 0)
    assert mp.inertia_kg_m2[0, 0] == pytest.approx(mp.inertia_kg_m2[1, 1], rel=1e-3)


def test_every_kind_in_catalogue_with_paper_sizes() -> None:
    cat = catalogue()
    assert {s.kind for s in cat.values()} == set(KINDS)
    for name in (
        "beaker_50ml",
        "beaker_100ml",
        "beaker_250ml",
        "beaker_500ml",
        "erlenmeyer_50ml",
        "erlenmeyer_100ml",
        "erlenmeyer_250ml",
        "reagent_bottle_100ml",
        "test_tube_16x150",
    ):
        assert name in cat


def test_radius_profiles() -> None:
    v = make_vessel("beaker_100ml")
    z = np.array([[0.035, 0.050], [0.2, -0.01]])
    r_out, r_in = v.outer_radius_at(z), v.inner_radius_at(z)
    assert r_out.shape == z.shape
    assert np.allclose(r_out[0], 0.025) and np.allclose(r_in[0], 0.0234)
    assert np.all(r_out[1] == 0.0) and np.all(r_in[1] == 0.0)
    assert float(v.inner_radius_at(0.001)) == 0.0  # inside the 2 mm base
    tube = make_vessel("test_tube_16x150")
    R, t = 0.008, 0.0011
    zs = np.array([0.002, 0.004, 0.006])
    assert np.allclose(tube.outer_radius_at(zs), np.sqrt(R**2 - (R - zs) ** 2), atol=3e-5)  # hemispherical bottom
    assert np.allclose(tube.inner_radius_at(zs), np.sqrt((R - t) ** 2 - (R - zs) ** 2), atol=3e-5)


def test_liquid_height_and_mass() -> None:
    v = make_vessel("erlenmeyer_50ml")
    assert v.liquid_height_m(0.0) == pytest.approx(v.inner_bottom_m)
    assert v.liquid_height_m(1.0) == pytest.approx(v.fill_line_m, abs=1e-9)
    heights = [v.liquid_height_m(f) for f in np.linspace(0, 1, 11)]
    assert np.all(np.diff(heights) > 0)
    # A cone narrows upward: equal volume steps raise the surface more and more.
    assert np.all(np.diff(heights, 2)[1:] > 0)
    assert v.liquid_mass_kg(0.5, liquid_density_kg_m3=1200.0) == pytest.approx(25e-6 * 1200.0)
    assert len(v.liquid_mesh(0.0).faces) == 0
    assert v.liquid_mesh(0.5) is v.liquid_mesh(0.5)  # cached


def test_seeded_variation_and_roundtrip() -> None:
    a, b, c = make_vessel("beaker_250ml", 7), make_vessel("beaker_250ml", 7), make_vessel("beaker_250ml", 8)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()
    exact = make_vessel("beaker_250ml")
    assert a.dims["outer_diameter_m"] != exact.dims["outer_diameter_m"]
    for seed in range(12):
        v = make_vessel("volumetric_flask_100ml", np.random.default_rng(seed))
        assert abs(v.capacity_m3 - 100e-6) < 0.10 * 100e-6
        assert v.inner_bottom_m < v.fill_line_m < v.height_m
    d = json.loads(json.dumps(a.to_dict()))
    r = Vessel.from_dict(d)
    assert r.to_dict() == a.to_dict()
    assert r.capacity_m3 == a.capacity_m3 and r.glass_mass_kg == a.glass_mass_kg
    assert np.array_equal(r.glass_mesh().vertices, a.glass_mesh().vertices)


@pytest.mark.parametrize("fill", [-0.1, 1.01, float("nan"), 50.0, "half"])
def test_bad_fill_is_input_error(fill: object) -> None:
    v = make_vessel("beaker_100ml")
    with pytest.raises(InputError, match="fill") as e:
        v.mass_properties(fill)  # type: ignore[arg-type]
    if fill == 50.0:
        assert "percentage" in str(e.value)
    with pytest.raises(InputError):
        v.liquid_mesh(fill)  # type: ignore[arg-type]


def test_bad_names_and_dims_are_input_errors() -> None:
    with pytest.raises(InputError, match=r"valid names: .*beaker_100ml"):
        make_vessel("beaker_123ml")
    dims = dict(catalogue()["beaker_100ml"].dims)
    with pytest.raises(InputError, match="wall_m must be a positive length"):
        Vessel("beaker", {**dims, "wall_m": -0.001}, 100e-6)
    with pytest.raises(InputError, match="over 2 m"):
        Vessel("beaker", {**dims, "height_m": 70.0}, 100e-6)
    with pytest.raises(InputError, match="missing"):
        Vessel("beaker", {k: v for k, v in dims.items() if k != "base_m"}, 100e-6)
    with pytest.raises(InputError, match="valid kinds"):
        Vessel("teapot", dims, 100e-6)
    with pytest.raises(InputError, match="exceeds the brim-full volume"):
        Vessel("beaker", {k: v for k, v in dims.items() if k != "fill_line_m"}, 300e-6)
    with pytest.raises(InputError, match="inconsistent"):
        Vessel("beaker", {**dims, "wall_m": 0.030}, 100e-6)
    with pytest.raises(InputError, match="liquid_density"):
        make_vessel("beaker_100ml").mass_properties(0.5, liquid_density_kg_m3=-1.0)
    with pytest.raises(InputError, match="lacks"):
        Vessel.from_dict({"kind": "beaker"})
    with pytest.raises(InputError, match="rng"):
        make_vessel("beaker_100ml", rng="seed")  # type: ignore[arg-type]


def test_beaker_spout_points_along_x() -> None:
    v = make_vessel("beaker_100ml")
    D = v.dims["spout_m"]
    assert pytest.approx(0.003) == D
    verts = v.glass_mesh().vertices
    rim = verts[verts[:, 2] > v.height_m - 1e-9]
    r_rim_body = 0.025 + 0.0009  # outer radius + rim flare
    assert rim[:, 0].max() == pytest.approx(r_rim_body + D, rel=1e-3)
    assert rim[:, 0].min() == pytest.approx(-r_rim_body, rel=2e-3)  # opposite side untouched
    assert v.glass_mesh().is_watertight and v.cavity_mesh().is_watertight
    plain = Vessel("beaker", {k: x for k, x in v.dims.items() if k != "spout_m"}, 100e-6)
    assert plain.glass_mesh().vertices[:, 0].max() < r_rim_body * 1.001
