"""Sampler, ranking (fast == exhaustive), frame invariance, gates, refusals and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_toys import given_only, side_grasp
from hypothesis import given, settings
from hypothesis import strategies as st

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.core.transform import RigidTransform, quat_to_matrix
from transgrasp.geometry import PointCloud, fit_object_frame, knn_normals
from transgrasp.grasp import (
    GateConfig,
    Refusal,
    SamplerConfig,
    TablePlane,
    gripper_collisions,
    sample_antipodal_grasps,
    score_grasps,
    transform_scene,
)
from transgrasp.grasp.analytic import cylinder_scene
from transgrasp.grasp.gripper import GripperConfig
from transgrasp.grasp.quality import ferrari_canny_q1, soft_finger_wrenches


@pytest.fixture(scope="module")
def noisy():
    sc = cylinder_scene(noise_m=0.0005, n_theta=56, n_axial=44, seed=1)
    cloud = PointCloud(sc.cloud.points, knn_normals(sc.cloud.points).astype(np.float64))
    geo = fit_object_frame(cloud, up_hint=sc.table.normal)
    cands = sample_antipodal_grasps(cloud, SamplerConfig(n_seeds=512, n_approaches=16, seed=0),
                                    scene_points=sc.scene_points, table=sc.table, object_id=7)
    return sc, cloud, geo, cands


def test_sampler_outputs_feasible_antipodal_candidates(noisy) -> None:
    sc, cloud, _, cands = noisy
    assert len(cands) >= 30 and cands.frame == "cam"
    assert np.all(cands.widths <= GripperConfig().stroke_m + 1e-12)
    assert np.all(cands.object_ids == 7)
    assert np.all(np.diff(cands.scores) <= 0) and cands.scores.max() <= 1.0
    R = cands.rotations
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    coll, _, hits = gripper_collisions(sc.scene_points, R, cands.translations, cands.widths, cands.depths,
                                       GripperConfig(), sc.table)
    assert not coll.any() and not hits.any()
    again = sample_antipodal_grasps(cloud, SamplerConfig(n_seeds=512, n_approaches=16, seed=0),
                                    scene_points=sc.scene_points, table=sc.table, object_id=7)
    np.testing.assert_array_equal(again.array, cands.array)


def test_raw_ranking_does_not_prefer_upright_centred_but_refined_does(noisy) -> None:
    sc, cloud, geo, cands = noisy
    s = score_grasps(cands, cloud, geo, given_only(), scene_points=sc.scene_points, table=sc.table)
    raw_top = cands[:5]
    assert isinstance(raw_top, GraspGroup)
    tilt_raw = np.degrees(np.abs(np.pi / 2 - np.arccos(np.clip(raw_top.approaches @ sc.axis, -1, 1))))
    off_raw = np.abs((raw_top.translations - sc.centre) @ sc.axis)
    assert np.mean(tilt_raw) > 10.0 or np.mean(off_raw) > 0.010  # the paper's failure mode
    best = s.choose()
    assert isinstance(best, Grasp)
    tilt = np.degrees(abs(np.pi / 2 - np.arccos(np.clip(best.approach @ sc.axis, -1, 1))))
    assert tilt < 8.0
    assert abs((best.translation - sc.centre) @ sc.axis) < 0.008
    assert best.score == pytest.approx(s.components["final"][s.order[0]])


def test_fast_top_k_equals_exhaustive_ranking(noisy) -> None:
    sc, cloud, geo, cands = noisy
    fast = score_grasps(cands, cloud, geo, given_only(top_k=5, q1_batch=2), scene_points=sc.scene_points,
                        table=sc.table)
    full = score_grasps(cands, cloud, geo, given_only(top_k=None), scene_points=sc.scene_points, table=sc.table)
    assert len(full.order) >= 5
    np.testing.assert_array_equal(fast.order[:5], full.order[:5])
    np.testing.assert_array_equal(fast.components["final"][fast.order[:5]], full.components["final"][full.order[:5]])
    # the fast path really skipped hulls
    assert (fast.q1_reason == "not_computed").sum() > (full.q1_reason == "not_computed").sum()
    # the bound is valid wherever Q1 is known
    known = np.isfinite(full.components["final"])
    assert np.all(full.components["final"][known] <= full.components["upper_bound"][known] + 1e-12)


@settings(max_examples=6, deadline=None)
@given(q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1),
       t=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_q1_invariant_to_rigid_transform(q: list[float], t: list[float]) -> None:
    rng = np.random.default_rng(0)
    n = 6
    contacts = np.stack([np.array([-0.03, 0, 0]) + rng.normal(0, 0.004, (n, 3)),
                         np.array([0.03, 0, 0]) + rng.normal(0, 0.004, (n, 3))], axis=1)
    normals = np.stack([np.array([-1.0, 0, 0]) + rng.normal(0, 0.1, (n, 3)),
                        np.array([1.0, 0, 0]) + rng.normal(0, 0.1, (n, 3))], axis=1)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    hint = np.tile([0.0, 0.0, 1.0], (n, 1))
    com = np.array([0.0, 0.002, 0.0])
    R = quat_to_matrix(np.asarray(q) / np.linalg.norm(q))
    tt = np.asarray(t)
    kw = {"mu": 0.5, "n_edges": 8, "torque_length_m": 0.03, "patch_radius_m": 0.005}
    q0, _ = ferrari_canny_q1(soft_finger_wrenches(contacts, normals, com, tangent_hint=hint, **kw))
    q1, _ = ferrari_canny_q1(soft_finger_wrenches(contacts @ R.T + tt, normals @ R.T, R @ com + tt,
                                                  tangent_hint=hint @ R.T, **kw))
    np.testing.assert_allclose(q1, q0, rtol=1e-7, atol=1e-12)


def test_whole_scene_transform_keeps_scores(cyl, cyl_geometry) -> None:
    T = RigidTransform.from_axis_angle([0.3, -1.0, 0.2], 0.7, [0.1, -0.2, 0.05], from_frame="cam", to_frame="cam")
    moved = transform_scene(cyl, T)
    g = side_grasp(cyl.centre + np.array([0.0, -0.01, -0.003]))
    geo_m = fit_object_frame(moved.cloud, up_hint=moved.table.normal)
    cfg = given_only(top_k=None, voxel_m=0.0)  # voxel thinning is tied to the frame's axes
    a = score_grasps(g, cyl.cloud, cyl_geometry, cfg, scene_points=cyl.scene_points,
                     table=cyl.table)
    b = score_grasps(g.transformed(T), moved.cloud, geo_m, cfg, scene_points=moved.scene_points,
                     table=moved.table)
    for k in ("radial", "angle", "centroid", "anti", "q1", "final"):
        np.testing.assert_allclose(b.components[k], a.components[k], rtol=1e-5, atol=1e-7, err_msg=k)


def test_gates_refuse_with_counted_reasons(cyl, cyl_geometry) -> None:
    g = GraspGroup(np.concatenate([side_grasp(cyl.centre + np.array([0, -h, 0])).array for h in (0.0, 0.01)]))
    cfg = given_only(gates=GateConfig(max_tilt_deg=30.0, max_centroid_offset_m=0.001))
    s = score_grasps(g, cyl.cloud, cyl_geometry, cfg, scene_points=cyl.scene_points, table=cyl.table)
    assert len(s.order) == 1  # only the centred one is within 1 mm
    tight = given_only(gates=GateConfig(max_centroid_offset_m=0.001))
    g2 = GraspGroup(np.concatenate([side_grasp(cyl.centre + np.array([0, -h, 0])).array for h in (0.005, 0.01)]))
    r = score_grasps(g2, cyl.cloud, cyl_geometry, tight, table=cyl.table).choose()
    assert isinstance(r, Refusal)
    assert r.reasons == {"centroid_offset": 2} and r.n_candidates == 2 and "centroid_offset: 2" in r.message
    wide = side_grasp(cyl.centre, width_m=0.12)
    r2 = score_grasps(wide, cyl.cloud, cyl_geometry, given_only(), table=cyl.table).choose()
    assert isinstance(r2, Refusal) and r2.reasons.get("width") == 1
    # a grasp whose fingertips reach below the table collides
    low = side_grasp(cyl.centre + cyl.axis * -0.045, approach=(0.0, 1.0, 0.2))
    r3 = score_grasps(low, cyl.cloud, cyl_geometry, given_only(top_k=None), table=cyl.table)
    assert r3.failures["collision"][0]


def test_zero_candidates_is_a_refusal(cyl, cyl_geometry) -> None:
    r = score_grasps(GraspGroup(), cyl.cloud, cyl_geometry, given_only()).choose()
    assert isinstance(r, Refusal) and r.reasons == {"no_candidates": 1}


def test_bad_input_gives_clear_errors(cyl, cyl_geometry) -> None:
    g = side_grasp(cyl.centre)
    with pytest.raises(InputError, match="no normals"):
        score_grasps(g, PointCloud(cyl.cloud.points), cyl_geometry)
    with pytest.raises(InputError, match="0 points"):
        sample_antipodal_grasps(PointCloud(np.zeros((0, 3)), np.zeros((0, 3))))
    with pytest.raises(InputError, match="NaN"):
        PointCloud(np.full((20, 3), np.nan), np.tile([0, 0, -1.0], (20, 1)))
    bad_scene = cyl.scene_points.copy()
    bad_scene[0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        score_grasps(g, cyl.cloud, cyl_geometry, scene_points=bad_scene)
    with pytest.raises(FrameMismatchError):
        score_grasps(GraspGroup(g.array, frame="base"), cyl.cloud, cyl_geometry)
    with pytest.raises(InputError, match="com"):
        score_grasps(g, cyl.cloud, cyl_geometry, com=np.array([np.nan, 0, 0]))
    with pytest.raises(InputError):
        TablePlane(np.zeros(3), 0.0)


def test_lying_vessel_gets_a_top_down_grasp_above_the_table() -> None:
    sc = cylinder_scene(lying=True, radius_m=0.025, height_m=0.12, n_theta=40, n_axial=50)
    geo = fit_object_frame(sc.cloud, up_hint=sc.table.normal)
    cands = sample_antipodal_grasps(sc.cloud, SamplerConfig(n_seeds=512), scene_points=sc.scene_points,
                                    table=sc.table, geometry=geo)
    s = score_grasps(cands, sc.cloud, geo, scene_points=sc.scene_points, table=sc.table)
    assert s.ideal_mode == "top"
    best = s.choose()
    assert isinstance(best, Grasp)
    down = -sc.table.normal
    assert np.degrees(np.arccos(best.approach @ down)) < 12.0
    assert abs(best.closing_axis @ sc.axis) < 0.2  # closes across the lying axis
    assert np.linalg.norm(best.translation - sc.centre) < 0.01
    tips = best.translation + best.depth * best.approach
    assert sc.table.height_of(tips[None])[0] > 0.0


@pytest.mark.parametrize(("top_k", "w_q"), [(1, 0.15), (3, 0.6), (8, 0.05)])
def test_fast_equals_exhaustive_for_other_weights(noisy, top_k: int, w_q: float) -> None:
    from transgrasp.grasp import ScoreWeights

    sc, cloud, geo, cands = noisy
    weights = ScoreWeights(raw=0.2, radial=0.1, angle=0.1, centroid=0.1, anti=0.2, q=w_q)
    fast = score_grasps(cands, cloud, geo, given_only(top_k=top_k, weights=weights), scene_points=sc.scene_points,
                        table=sc.table)
    full = score_grasps(cands, cloud, geo, given_only(top_k=None, weights=weights), scene_points=sc.scene_points,
                        table=sc.table)
    np.testing.assert_array_equal(fast.order[:top_k], full.order[:top_k])
    np.testing.assert_array_equal(fast.components["final"][fast.order[:top_k]],
                                  full.components["final"][full.order[:top_k]])


def test_collision_gate_covers_the_approach_path(noisy) -> None:
    """A wall 15 cm toward the camera: clear of the gripper at its grasp poses, in the way of approaches from there."""
    sc, cloud, geo, cands = noisy
    front = cloud.points[:, 2].min() - 0.15
    ys, xs = np.meshgrid(np.linspace(-0.05, 0.10, 40), np.linspace(-0.08, 0.08, 40))
    wall = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, front)])
    scene = np.concatenate([sc.scene_points, wall])
    exhaustive = given_only(top_k=None)
    no_path = given_only(top_k=None, gates=GateConfig(approach_path_m=()))
    with_path = score_grasps(cands, cloud, geo, exhaustive, scene_points=scene, table=sc.table)
    without = score_grasps(cands, cloud, geo, no_path, scene_points=scene, table=sc.table)
    g = GripperConfig()

    def blocked(idx: np.ndarray) -> np.ndarray:
        R, t = cands.rotations[idx], cands.translations[idx]
        hit = np.zeros(len(idx), dtype=bool)
        for back_m in (0.03, 0.06, 0.10):
            hit |= gripper_collisions(wall, R, t - back_m * R[:, :, 0], cands.widths[idx], cands.depths[idx], g)[0]
        return hit

    # without the path check some passing grasps would drive the palm through the wall on the way in ...
    assert blocked(without.order).any()
    # ... with it none does, and fewer candidates pass
    assert not blocked(with_path.order).any()
    assert len(with_path.order) < len(without.order)
