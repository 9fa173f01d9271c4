"""The refiner's side sweep (narrow free windows around a crowded vessel) and the stray-return filter of the
collision tests."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_toys import given_only, side_grasp

from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane
from transgrasp.grasp import RefineConfig, Refusal, score_grasps
from transgrasp.grasp.gripper import GripperConfig, gripper_collisions
from transgrasp.grasp.sampler import SideSweepConfig, drop_isolated_points, side_sweep_grasps

# camera frame: x right, y down, z forward; the table is y = 0.10 (up = -y); a 60 mm cylinder, 100 mm tall, 0.6 m away
UP = np.array([0.0, -1.0, 0.0])
TABLE = TablePlane(UP, 0.10)
R_M, H_M = 0.03, 0.10
CENTRE = np.array([0.0, 0.10 - H_M / 2, 0.6])
GAP = np.array([np.sin(np.radians(30)), 0.0, -np.cos(np.radians(30))])  # toward the camera, turned 30° to the right


def _cylinder(radius: float, height: float, base: np.ndarray, step: float = 0.003) -> tuple[np.ndarray, np.ndarray]:
    """The whole surface of an upright cylinder standing on the table at ``base`` (its axis' foot): points, normals."""
    n_t = max(8, int(np.ceil(2 * np.pi * radius / step)))
    t = np.linspace(0, 2 * np.pi, n_t, endpoint=False)
    s = np.linspace(0.0, height, round(height / step) + 1)
    T, S = np.meshgrid(t, s)
    radial = np.stack([np.cos(T), np.zeros_like(T), np.sin(T)], -1).reshape(-1, 3)
    pts = base + S.reshape(-1, 1) * UP + radius * radial
    return pts, radial


def _target() -> tuple[PointCloud, ObjectGeometry]:
    pts, nrm = _cylinder(R_M, H_M, CENTRE - UP * (H_M / 2))
    geo = ObjectGeometry(centroid=CENTRE.copy(), axis=UP.copy(), radius=R_M, height=H_M,
                         extents=np.array([H_M, 2 * R_M, 2 * R_M]), axis_method="model")
    return PointCloud(pts, nrm), geo


def _posts(open_half_deg: float | None, distance_m: float = 0.15) -> np.ndarray:
    """Dense 20 mm posts, 160 mm tall, every 15° around the target at ``distance_m``, except within
    ``open_half_deg`` of GAP (None: a closed ring)."""
    out = []
    e1 = GAP
    e2 = np.cross(UP, e1)
    for deg in np.arange(0.0, 360.0, 15.0):
        if open_half_deg is not None and min(deg, 360 - deg) <= open_half_deg:
            continue
        d = np.cos(np.radians(deg)) * e1 + np.sin(np.radians(deg)) * e2
        foot = CENTRE - UP * (H_M / 2) + distance_m * d
        out.append(_cylinder(0.01, 0.16, foot)[0])
    return np.concatenate(out)


def _tilt_deg(a: np.ndarray) -> float:
    return float(np.degrees(np.arcsin(abs(float(a @ UP)))))


def test_sweep_grid_is_centred_on_the_axis_and_as_wide_as_the_object() -> None:
    cloud, geo = _target()
    g = GripperConfig()
    cfg = SideSweepConfig(height_step_m=0.01, azimuth_step_deg=10.0, elevations_deg=(0.0, 20.0))
    sw = side_sweep_grasps(cloud.points, cloud.normals, geo, cfg, g, table=TABLE, object_id=3)
    assert len(sw) > 0 and np.all(sw.object_ids == 3)
    rel = sw.translations - CENTRE
    along = rel @ UP
    # on the axis (the closing line crosses it), at multiples of 10 mm from the centroid, pads inside the height
    np.testing.assert_allclose(np.linalg.norm(rel - along[:, None] * UP, axis=1), 0.0, atol=1e-3)
    np.testing.assert_allclose(along / 0.01, np.round(along / 0.01), atol=1e-6)
    assert np.abs(along).max() <= H_M / 2 - g.finger_width_m / 2 + 1e-9
    # opened to the diameter (the sampled surface's polygon) plus 5 mm clearance per side
    np.testing.assert_allclose(sw.widths, 2 * R_M + 2 * g.clearance_m, atol=1e-3)
    # closing horizontal, approaches tilted 0° or 20° (from above), all from the camera's side
    np.testing.assert_allclose(sw.closing_axes @ UP, 0.0, atol=1e-9)
    tilts = np.degrees(np.arcsin(np.clip(-(sw.approaches @ UP), -1, 1)))
    assert set(np.round(tilts, 6)) == {0.0, 20.0}
    view = sw.translations / np.linalg.norm(sw.translations, axis=1, keepdims=True)
    assert np.all(np.einsum("ni,ni->n", sw.approaches, view) >= -1e-9)
    # heights -40 ... 40 mm (the 20 mm pads inside the 100 mm height); 36 azimuths, the camera's half: 18 (19 with
    # the boundary) per height and tilt
    assert sorted(set(np.round(along, 6))) == pytest.approx([-0.04, -0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03, 0.04])
    assert 9 * 2 * 18 <= len(sw) <= 9 * 2 * 19
    # a height window keeps only the heights inside it
    win = side_sweep_grasps(cloud.points, cloud.normals, geo, cfg, g, table=TABLE, height_window_m=(0.0, 0.015))
    assert set(np.round((win.translations - CENTRE) @ UP, 6)) == {0.0, 0.01}
    off = side_sweep_grasps(cloud.points, cloud.normals, geo, SideSweepConfig(enabled=False), g, table=TABLE)
    assert len(off) == 0


def test_only_the_free_window_between_neighbours_is_chosen_horizontal_and_centred() -> None:
    """No generator candidates at all: the sweep alone finds the one horizontal approach the posts leave open."""
    cloud, geo = _target()
    posts = _posts(open_half_deg=40.0)
    scene = np.concatenate([cloud.points, posts])
    s = score_grasps(GraspGroup(), cloud, geo, RefineConfig(), scene_points=scene, table=TABLE)
    choice = s.choose()
    assert isinstance(choice, Grasp)
    assert s.components["swept"][s.order[0]] == 1.0 and not s.given.any()
    assert _tilt_deg(choice.approach) < 1e-6
    # it comes in through the gap: the gripper sits on GAP's side, within the open 40° (less the palm's reach)
    assert np.degrees(np.arccos(np.clip(-choice.approach @ GAP, -1, 1))) < 40.0
    rel = choice.translation - CENTRE
    assert np.linalg.norm(rel) < 1e-3  # at the centroid, on the axis
    assert choice.width == pytest.approx(2 * R_M + 2 * GripperConfig().clearance_m, abs=1e-3)
    # and it is truly free: fingers and palm clear of the posts at the grasp and along the approach path
    g = GripperConfig()
    for back in (0.0, 0.03, 0.06, 0.10):
        at = (choice.translation - back * choice.approach)[None]
        hit, _, _ = gripper_collisions(posts, choice.rotation[None], at, np.array([choice.width]),
                                       np.array([choice.depth]), g, TABLE)
        assert not hit[0]
    # the posts are real obstacles: the grasps tested before the chosen one were turned down for colliding
    assert s.failures["collision"].sum() > 0


def test_a_closed_ring_of_neighbours_is_still_refused() -> None:
    cloud, geo = _target()
    scene = np.concatenate([cloud.points, _posts(open_half_deg=None)])
    r = score_grasps(GraspGroup(), cloud, geo, RefineConfig(), scene_points=scene, table=TABLE).choose()
    assert isinstance(r, Refusal) and r.reasons.get("collision", 0) > 0
    # with the sweep off the refiner scores only what it is given: nothing
    r2 = score_grasps(GraspGroup(), cloud, geo, given_only(), scene_points=scene, table=TABLE).choose()
    assert isinstance(r2, Refusal) and r2.reasons == {"no_candidates": 1}


def test_branch_and_bound_equals_exhaustive_with_the_sweep() -> None:
    cloud, geo = _target()
    scene = np.concatenate([cloud.points, _posts(open_half_deg=60.0)])
    given = side_grasp(CENTRE + np.array([0.0, 0.0, 0.0]), approach=(0.0, 0.0, 1.0), width_m=0.07, score=0.9)
    fast = score_grasps(given, cloud, geo, RefineConfig(top_k=5), scene_points=scene, table=TABLE)
    full = score_grasps(given, cloud, geo, RefineConfig(top_k=None), scene_points=scene, table=TABLE)
    assert len(full.order) >= 5
    np.testing.assert_array_equal(fast.order[:5], full.order[:5])
    # the given candidate stays first in the input order; the raw column of the swept ones is their own score
    assert fast.given.tolist() == [True] + [False] * (len(fast) - 1)
    assert fast.components["raw"][0] == pytest.approx(0.9)


def test_drop_isolated_points_keeps_surfaces_and_thin_rods_but_not_stray_returns() -> None:
    rng = np.random.default_rng(4)
    xs, ys = np.meshgrid(np.arange(0, 0.05, 0.004), np.arange(0, 0.05, 0.004))
    patch = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.5)])  # a surface seen every 4 mm
    rod = np.column_stack([np.full(20, 0.2), np.arange(20) * 0.004, np.full(20, 0.5)])  # one return every 4 mm
    stray = rng.uniform(-0.3, -0.1, (15, 3)) + np.array([0, 0, 0.6])  # single returns centimetres apart
    stray = stray[np.linalg.norm(stray[:, None] - stray[None], axis=2).__add__(np.eye(15)).min(axis=1) > 0.02]
    assert len(stray) >= 5
    pts = np.concatenate([patch, rod, stray])
    kept = drop_isolated_points(pts, 0.006, 2)
    assert len(kept) == len(patch) + len(rod)
    assert not np.isin(stray.view("f8,f8,f8"), kept.view("f8,f8,f8")).any()
    # a pair of returns 2 mm apart still has only one neighbour each: dropped at 2, kept at 1
    pair = np.array([[0.0, 0.0, 0.0], [0.002, 0.0, 0.0]])
    assert len(drop_isolated_points(pair, 0.006, 2)) == 0 and len(drop_isolated_points(pair, 0.006, 1)) == 2
    np.testing.assert_array_equal(drop_isolated_points(pts, 0.006, 0), pts)


def test_stray_returns_in_the_palm_do_not_veto_a_grasp_but_a_real_obstacle_does() -> None:
    cloud, geo = _target()
    g = GripperConfig()
    grasp = side_grasp(CENTRE, approach=(0.0, 0.0, 1.0), width_m=2 * R_M + 2 * g.clearance_m, depth_m=0.025)
    # three single returns 1-3 cm apart inside the palm's volume (behind the fingers, toward the camera)
    stray = CENTRE + np.array([[0.0, 0.0, -0.08], [0.02, 0.01, -0.09], [-0.015, -0.01, -0.1]])
    # an opaque obstacle at the same place: a 30 mm patch seen every 3 mm
    xs, ys = np.meshgrid(np.arange(-0.015, 0.015, 0.003), np.arange(-0.015, 0.015, 0.003))
    wall = CENTRE + np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, -0.09)])
    cfg = given_only(top_k=None)
    clean = score_grasps(grasp, cloud, geo, cfg, scene_points=cloud.points, table=TABLE)
    noisy = score_grasps(grasp, cloud, geo, cfg, scene_points=np.concatenate([cloud.points, stray]), table=TABLE)
    blocked = score_grasps(grasp, cloud, geo, cfg, scene_points=np.concatenate([cloud.points, wall]), table=TABLE)
    assert not clean.failures["collision"][0] and isinstance(clean.choose(), Grasp)
    assert not noisy.failures["collision"][0] and isinstance(noisy.choose(), Grasp)
    assert blocked.failures["collision"][0] and isinstance(blocked.choose(), Refusal)
    # the stray returns would veto it without the filter (they do lie in the palm)
    strict = score_grasps(grasp, cloud, geo, given_only(top_k=None, isolated_min_neighbours=0),
                          scene_points=np.concatenate([cloud.points, stray]), table=TABLE)
    assert strict.failures["collision"][0]


def test_the_raw_strategy_picks_among_the_given_candidates_only() -> None:
    from transgrasp.trials.grasping import pick_candidate

    cloud, geo = _target()
    # a poor given candidate (raw 0.2, 25 mm off-centre): the swept ones outscore it on raw too
    given = side_grasp(CENTRE + 0.025 * UP, approach=(0.0, 0.0, 1.0), width_m=0.07, score=0.2)
    s = score_grasps(given, cloud, geo, RefineConfig(), scene_points=cloud.points, table=TABLE)
    assert np.nanmax(s.components["raw"][1:]) > 0.2  # the swept ones the ranking reached (NaN: not reached)
    assert pick_candidate(s, "raw") == (0, "")
    i, _ = pick_candidate(s, "refined")
    assert i is not None and i > 0 and s.components["swept"][i] == 1.0  # the centred sweep grasp wins on S_final
    none_given = score_grasps(GraspGroup(), cloud, geo, RefineConfig(), scene_points=cloud.points, table=TABLE)
    j, why = pick_candidate(none_given, "raw")
    assert j is None and "no antipodal candidate" in why
    assert pick_candidate(none_given, "refined")[0] is not None
