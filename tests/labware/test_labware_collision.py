"""Labware collision pieces: convex, cover the glass volume, never enter the cavity; CLI and picture."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.path import Path as MPath
from scipy.spatial import ConvexHull

from transgrasp.cli import main
from transgrasp.core.errors import InputError
from transgrasp.labware import make_vessel, render_catalogue_png
from transgrasp.labware.profiles import spout_push


def _samples(v, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    R, H = v.max_outer_radius_m * 1.05, v.height_m
    p = np.column_stack([rng.uniform(-R, R, n), rng.uniform(-R, R, n), rng.uniform(-1e-3, H + 1e-3, n)])
    box_volume = (2 * R) ** 2 * (H + 2e-3)
    return p, np.hypot(p[:, 0], p[:, 1]), np.array(box_volume)


@pytest.mark.parametrize(
    "name", ["beaker_100ml", "test_tube_16x150", "volumetric_flask_100ml", "graduated_cylinder_10ml"]
)
def test_pieces_cover_glass_and_stay_out_of_cavity(name: str) -> None:
    v = make_vessel(name)
    pieces = v.collision_pieces(sectors=20)
    p, r, box_volume = _samples(v, 60000, seed=1)
    # Independent membership: the point's (r, z) inside the meridional glass polygon.
    in_glass = MPath(v.glass_section).contains_points(np.column_stack([r, p[:, 2]]))  # lip-free section
    in_piece = np.zeros(len(p), dtype=bool)
    for piece in pieces:
        in_piece |= piece.contains(p)
    union = in_piece.mean() * box_volume
    assert union == pytest.approx(v.glass_volume_m3, rel=0.10)
    assert (in_glass & in_piece).sum() / in_glass.sum() > 0.85
    lip = spout_push(v.dims, np.arctan2(p[:, 1], p[:, 0]), p[:, 2])  # a beaker's lip widens the cavity
    cavity = (
        (r < v.inner_radius_at(p[:, 2]) + lip - 1e-6) & (p[:, 2] > v.inner_bottom_m + 1e-6) & (p[:, 2] < v.height_m)
    )
    assert cavity.sum() > 1000
    assert not np.any(cavity & in_piece)


def test_pieces_are_convex_boxes_or_hulls() -> None:
    for name in ("test_tube_16x150", "erlenmeyer_50ml"):
        for piece in make_vessel(name).collision_pieces(sectors=16):
            hull = ConvexHull(piece.vertices_m)
            assert hull.volume > 0
            # Every given vertex is a hull vertex or on it: MuJoCo's hull is the piece itself.
            assert np.all(piece.vertices_m @ hull.equations[:, :3].T + hull.equations[:, 3] < 1e-9)
            if piece.kind == "box":
                h = piece.half_sizes_m
                assert h is not None and np.all(h > 0)
                assert hull.volume == pytest.approx(8 * np.prod(h), rel=1e-9)
                local = piece.T_obj_piece.inverse().apply(piece.vertices_m)
                assert np.allclose(np.abs(local), h)


def test_box_wall_has_exact_thickness() -> None:
    tube = make_vessel("test_tube_16x150")
    boxes = [p for p in tube.collision_pieces(sectors=20) if p.kind == "box"]
    assert len(boxes) == 20
    for b in boxes:
        assert 2 * b.half_sizes_m[0] == pytest.approx(0.0011, abs=1e-12)  # radial extent = wall
        inner_face = b.T_obj_piece.apply([-b.half_sizes_m[0], 0.0, 0.0])
        assert np.hypot(inner_face[0], inner_face[1]) == pytest.approx(0.008 - 0.0011, abs=1e-12)


def test_bad_collision_arguments() -> None:
    v = make_vessel("beaker_50ml")
    with pytest.raises(InputError, match="sectors"):
        v.collision_pieces(sectors=3)
    with pytest.raises(InputError, match="tol_m"):
        v.collision_pieces(tol_m=-1.0)


def test_cli_list_and_render(tmp_path, capsys) -> None:
    assert main(["labware", "--list"]) == 0
    out = capsys.readouterr().out
    assert "beaker_100ml" in out and "volumetric_flask_100ml" in out
    png = tmp_path / "labware.png"
    assert main(["labware", "--render", str(png), "--fill", "0.3"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000
    assert main(["labware"]) == 2
    assert main(["labware", "--render", str(tmp_path / "x.png"), "--fill", "2"]) == 2
    with pytest.raises(InputError, match=r"\.png"):
        render_catalogue_png(tmp_path / "x.jpg")
