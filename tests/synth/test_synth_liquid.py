"""Liquid at rest in lying and tilted vessels: volume, a level free surface, no spilling."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.synth.camera import d435_intrinsics
from transgrasp.synth.config import SynthConfig
from transgrasp.synth.generate import sample_rng
from transgrasp.synth.liquid import spill_level, tilted_liquid_mesh, volume_below
from transgrasp.synth.scene import sample_scene
from transgrasp.synth.vessels import holds_liquid_lying


def _closed_cylinder() -> trimesh.Trimesh:
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.12, sections=48)
    cyl.apply_translation([0.0, 0.0, 0.06])  # object frame: base at z = 0, axis +z
    return cyl


def test_lying_cylinder_half_full_has_half_the_volume_and_a_level_top() -> None:
    interior = _closed_cylinder()
    # lying along world x, then rolled 30° about its own axis and yawed: any lying pose
    z, y = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    R = axis_angle_to_matrix(z, 0.7) @ axis_angle_to_matrix(y, np.pi / 2) @ axis_angle_to_matrix(z, np.radians(30))
    T_world_obj = RigidTransform(R, np.array([0.1, -0.2, 0.03]), from_frame="obj", to_frame="world")
    up_obj = R.T @ np.array([0.0, 0.0, 1.0])
    liquid, _ = tilted_liquid_mesh(interior, up_obj, 0.5 * interior.volume)
    assert liquid.is_watertight and liquid.is_winding_consistent
    assert liquid.volume == pytest.approx(0.5 * interior.volume, rel=0.02)
    world = trimesh.Trimesh(T_world_obj.apply(np.asarray(liquid.vertices)), liquid.faces, process=False)
    top = world.face_normals[:, 2] > 0.999
    assert top.sum() >= 2
    z_top = world.triangles[top][..., 2]
    assert np.ptp(z_top) < 1e-9  # the free surface is horizontal in the world...
    # ...at the height of the cylinder's axis (half full, lying), and everything else lies below it
    axis_z = T_world_obj.apply(np.array([[0.0, 0.0, 0.06]]))[0, 2]
    assert z_top.mean() == pytest.approx(axis_z, abs=1e-4)
    assert world.vertices[:, 2].max() <= z_top.max() + 1e-9


def test_volume_below_matches_an_upright_cylinder_by_hand() -> None:
    interior = _closed_cylinder()
    up = np.array([0.0, 0.0, 1.0])
    assert volume_below(interior, up, 0.03) == pytest.approx(0.25 * interior.volume, rel=1e-9)
    with pytest.raises(InputError, match="volume"):
        tilted_liquid_mesh(interior, up, 1.5 * interior.volume)


def test_spill_level_is_the_lowest_point_of_the_mouth() -> None:
    # mouth of radius 1 cm at z = 0.1 m; axis horizontal (lying), up = -x: lowest point 1 cm below the axis
    rim, axis = np.array([0, 0, 0.1]), np.array([0, 0, 1.0])
    assert spill_level(rim, axis, 0.01, np.array([-1.0, 0, 0])) == pytest.approx(-0.01)
    # upright: the whole rim is at the mouth height
    assert spill_level(rim, axis, 0.01, np.array([0, 0, 1.0])) == pytest.approx(0.1)


def test_lying_vessels_in_scenes_hold_level_liquid_below_their_mouth() -> None:
    cfg = SynthConfig().scene
    cfg.lying_probability = 1.0
    cfg.clutter_vessels = (4, 4)
    cfg.clutter_distractors = (0, 0)
    cfg.vessel_names = ("reagent_bottle_250ml", "reagent_bottle_100ml", "beaker_100ml")
    cfg.liquid_weights = {"clear": 1.0}
    cfg.fill_range = (0.05, 0.9)
    filled = 0
    for k in range(3):
        scene = sample_scene(sample_rng(11, k), cfg, "clutter", d435_intrinsics(80, 60))
        for obj in scene.objects:
            assert not obj.upright
            if not holds_liquid_lying(obj.vessel):
                assert obj.liquid is None and obj.fill_fraction == 0.0  # a wide mouth holds nothing lying
                continue
            if obj.liquid is None:
                continue
            filled += 1
            parts = {p.name.rsplit("_", 1)[1]: p for p in obj.pieces_obj}
            wet, free = parts["wet"], parts["free"]
            body = trimesh.Trimesh(np.concatenate([wet.vertices_world, free.vertices_world]),
                                   np.concatenate([wet.faces, free.faces + len(wet.vertices_world)]))
            body.merge_vertices()
            # the recorded fill is the liquid's volume over the capacity, as for upright vessels
            assert obj.to_meta()["fill_fraction"] == pytest.approx(abs(body.volume) / obj.vessel.capacity_m3, rel=0.01)
            top_world = obj.T_world_obj.apply(parts["free"].vertices_world)
            assert np.ptp(top_world[:, 2]) < 1e-6  # level in the world at the settled pose
            r_mouth, z_rim = obj.vessel.inner_profile[-1]
            a = np.linspace(0, 2 * np.pi, 73)
            ring = np.stack([r_mouth * np.cos(a), r_mouth * np.sin(a), np.full(73, z_rim)], axis=1)
            assert top_world[:, 2].max() < obj.T_world_obj.apply(ring)[:, 2].min()  # nothing spills over the mouth
    assert filled >= 2
