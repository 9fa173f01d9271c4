"""``gripper_path_collides`` (every retreat in one pass, a prepared ``collision_scene``) against OR-ing
``gripper_collides`` over the retreats one by one, as the refiner did before."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import quat_to_matrix
from transgrasp.grasp.analytic import cylinder_scene
from transgrasp.grasp.gripper import GripperConfig, collision_scene, gripper_collides, gripper_path_collides


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_path_collides_equals_sequential_or(seed: int) -> None:
    sc = cylinder_scene(radius_m=0.03, height_m=0.1, n_theta=32, n_axial=28, noise_m=0.0005, seed=seed)
    rng = np.random.default_rng(seed)
    scene_pts = np.concatenate([sc.scene_points, sc.centre + rng.normal(0.0, 0.15, (300, 3))])
    n = 300
    R = np.stack([quat_to_matrix(v / np.linalg.norm(v)) for v in rng.normal(size=(n, 4))])
    t = sc.centre + rng.normal(0.0, 0.12, (n, 3))
    w, d = rng.uniform(0.02, 0.09, n), rng.uniform(0.005, 0.04, n)
    g = GripperConfig()
    m = 0.5 * np.sqrt(3) * 0.003
    retreats = (0.0, 0.03, 0.06, 0.10)
    mixed = 0
    for table in (sc.table, None):
        for k in (0, 1, 2, 5):
            ref = np.zeros(n, dtype=bool)
            for back in retreats:
                ref |= gripper_collides(scene_pts, R, t - back * R[:, :, 0], w, d, g, table, margin_m=m,
                                        min_collision_points=k)
            mixed += 0 < ref.sum() < n
            prepared = collision_scene(scene_pts, table, 0.002)
            for pts in (scene_pts, prepared):
                fast = gripper_path_collides(pts, R, t, w, d, g, table, retreats_m=retreats, margin_m=m,
                                             min_collision_points=k)
                np.testing.assert_array_equal(fast, ref)
            np.testing.assert_array_equal(
                gripper_collides(prepared, R, t, w, d, g, table, margin_m=m, min_collision_points=k),
                gripper_collides(scene_pts, R, t, w, d, g, table, margin_m=m, min_collision_points=k))
    assert mixed >= 4  # non-trivial: some grasps hit, some are free
    with pytest.raises(InputError):
        gripper_collides(collision_scene(scene_pts, None), R, t, w, d, g, sc.table)
    assert gripper_path_collides(scene_pts, R[:0], t[:0], w[:0], d[:0], g, sc.table).shape == (0,)
