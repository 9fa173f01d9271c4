"""The lab look (``scene.lab``, clear plastics, vessel extras): determinism, that options take effect, validation."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.synth.camera import d435_intrinsics
from transgrasp.synth.config import SynthConfig, validate_config
from transgrasp.synth.generate import generate_sample, sample_rng
from transgrasp.synth.imaging import denoise_where
from transgrasp.synth.render import select_variant
from transgrasp.synth.scene import sample_scene


def _cfg() -> SynthConfig:
    cfg = SynthConfig()
    cfg.render.spp = 2
    cfg.render.max_depth = 6
    cfg.scene.clutter_vessels = (2, 3)
    cfg.scene.clutter_distractors = (0, 1)
    cfg.scene.texture_size = 32
    cfg.scene.settle_seconds = 0.0
    return cfg


def test_same_seed_gives_byte_identical_rgb_and_another_seed_does_not() -> None:
    select_variant()
    cfg = _cfg()
    a = generate_sample(cfg, seed=11, index=2, scenario="clutter", width=40, height=30)
    b = generate_sample(cfg, seed=11, index=2, scenario="clutter", width=40, height=30)
    c = generate_sample(cfg, seed=12, index=2, scenario="clutter", width=40, height=30)
    assert a.rgb.tobytes() == b.rgb.tobytes()
    assert a.depth_raw_m.tobytes() == b.depth_raw_m.tobytes()
    assert a.meta["randomisation"] == b.meta["randomisation"]
    assert a.rgb.tobytes() != c.rgb.tobytes()
    assert a.meta["randomisation"]["scene"]["bench"]["material"] in ("laminate", "white", "epoxy", "steel", "wood")


def _top_rows_world(sample) -> tuple[np.ndarray, np.ndarray]:
    """World points of the top 3 rows' ground-truth depth and their hit mask."""
    meta = sample.meta
    intr = d435_intrinsics(meta["intrinsics"]["width"], meta["intrinsics"]["height"])
    T = np.asarray(meta["T_world_cam"])
    z = sample.depth_gt_m[:3].astype(np.float64)
    v, u = np.mgrid[0:3, 0 : intr.width]
    cam = np.stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z], axis=-1)
    world = cam @ T[:3, :3].T + T[:3, 3]
    return world, z > 0


def test_with_bench_edge_share_one_the_top_rows_see_the_room_beyond_the_bench() -> None:
    cfg = _cfg()
    cfg.scene.lab.bench_edge_share = 1.0
    cfg.scene.camera_elevation_deg = (20.0, 35.0)
    cfg.scene.camera_distance_m = (0.6, 1.0)
    for index in range(3):
        s = generate_sample(cfg, seed=4, index=index, scenario="single", width=64, height=48, render_rgb=False)
        bench = s.meta["randomisation"]["scene"]["bench"]
        assert bench["edge_wanted"] and bench["edge_in_view"]
        world, hit = _top_rows_world(s)
        on_bench_top = hit & (np.abs(world[..., 2]) < 1e-3)
        assert on_bench_top.mean() < 0.2  # floor, wall, room objects, windows or sky: not the bench
        assert (world[..., 2][hit] < -0.3).any() or (world[..., 2][hit] > 0.05).any()  # the room is there


def test_with_bench_edge_share_zero_the_top_rows_stay_on_the_bench() -> None:
    cfg = _cfg()
    cfg.scene.lab.bench_edge_share = 0.0
    cfg.scene.camera_elevation_deg = (45.0, 60.0)
    for index in range(2):
        s = generate_sample(cfg, seed=4, index=index, scenario="single", width=64, height=48, render_rgb=False)
        assert not s.meta["randomisation"]["scene"]["bench"]["edge_in_view"]
        world, hit = _top_rows_world(s)
        assert (hit & (np.abs(world[..., 2]) < 1e-3)).mean() > 0.9


def _scene(cfg: SynthConfig, index: int, scenario: str = "clutter"):
    return sample_scene(sample_rng(9, index), cfg.scene, scenario, d435_intrinsics(32, 24))


def test_plastic_vessels_get_an_ior_in_range_and_a_haze_glass_stays_smooth() -> None:
    cfg = _cfg()
    cfg.scene.plastic_probability = 1.0
    vessels = [o for k in range(3) for o in _scene(cfg, k).objects if o.transparent]
    assert vessels
    for o in vessels:
        meta = o.to_meta()
        assert meta["material"] == "plastic"
        assert 1.49 <= meta["glass_ior"] <= 1.59
        assert 0.0 <= meta["haze_alpha"] <= cfg.scene.plastic_haze_range[1]
        glass = next(p for p in o.pieces_obj if p.name.endswith("_glass"))
        assert glass.bsdf["int_ior"] == meta["glass_ior"] and glass.bsdf.get("alpha", 0.0) == meta["haze_alpha"]
    cfg.scene.plastic_probability = 0.0
    for o in (o for o in _scene(cfg, 0).objects if o.transparent):
        assert o.to_meta()["material"] == "glass" and 1.47 <= o.to_meta()["glass_ior"] <= 1.52
        assert "alpha" not in next(p for p in o.pieces_obj if p.name.endswith("_glass")).bsdf


def test_foot_rings_and_caps_appear_when_asked_for_and_not_otherwise() -> None:
    cfg = _cfg()
    cfg.scene.base_probability = 1.0
    cfg.scene.cap_probability = 1.0
    cfg.scene.graduation_probability = 1.0
    cfg.scene.vessel_names = ("beaker_100ml", "reagent_bottle_100ml")
    objs = [o for k in range(2) for o in _scene(cfg, k).objects if o.transparent]
    for o in objs:
        names = {p.name.split("_", 1)[1] for p in o.pieces_obj}
        assert {"base", "marks"} <= names
        assert ("cap" in names) == (o.name.startswith("reagent_bottle"))
        assert set(o.to_meta()["extras"]) >= {"base", "graduations"}
    cfg.scene.base_probability = cfg.scene.cap_probability = cfg.scene.graduation_probability = 0.0
    for o in (o for o in _scene(cfg, 0).objects if o.transparent):
        assert not any(p.name.endswith(("_base", "_cap", "_marks")) for p in o.pieces_obj)


def test_lab_off_gives_the_earlier_table_and_no_room() -> None:
    cfg = _cfg()
    cfg.scene.lab.enabled = False
    scene = _scene(cfg, 0)
    assert not any(p.name.startswith("room") for p in scene.background)
    assert "bench" not in scene.record
    cfg.scene.lab.enabled = True
    scene = _scene(cfg, 0)
    assert {"table", "room_floor", "room_wall"} <= {p.name for p in scene.background}
    for p in scene.background:  # the room is a backdrop (paths end there after a diffuse bounce), the bench is not
        assert p.backdrop == p.name.startswith("room")


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("scene.plastic_ior_range", (1.59, 1.49)),
        ("scene.plastic_ior_range", (0.5, 1.5)),
        ("scene.plastic_probability", 1.5),
        ("scene.camera_elevation_deg", (20.0, 95.0)),
        ("scene.lab.bench_edge_share", -0.1),
        ("scene.lab.laminate_albedo_range", (0.2, 1.2)),
        ("scene.lab.bench_width_m", (2.0, 1.0)),
        ("scene.lab.windows", (-1, 2)),
        ("scene.lab.bench_materials", {"marble": 1.0}),
        ("scene.lab.bench_materials", {"steel": 0.0}),
        ("camera.saturation_range", (1.2, 0.8)),
        ("render.glass_denoise_strength", -1.0),
    ],
)
def test_bad_ranges_are_refused(path: str, value: object) -> None:
    cfg = SynthConfig()
    node: object = cfg
    *parents, leaf = path.split(".")
    for p in parents:
        node = getattr(node, p)
    setattr(node, leaf, value)
    with pytest.raises(InputError, match=leaf):
        validate_config(cfg)
    with pytest.raises(InputError):
        generate_sample(cfg, seed=0, index=0, scenario="single", width=16, height=12, render_rgb=False)


def test_defaults_and_presets_validate() -> None:
    from transgrasp.core.config import load_yaml

    validate_config(SynthConfig())
    for name in ("synth_default", "synth_fast"):
        validate_config(load_yaml(SynthConfig, f"configs/{name}.yaml"))


def test_glass_denoise_smooths_inside_the_mask_only() -> None:
    rng = np.random.default_rng(0)
    img = (0.2 + 0.05 * rng.standard_normal((40, 60, 3))).clip(0.01, None).astype(np.float32)
    mask = np.zeros((40, 60), bool)
    mask[10:30, 10:30] = True
    out = denoise_where(img, mask, 12.0)
    assert out[15:25, 15:25].std() < 0.6 * img[15:25, 15:25].std()
    assert np.array_equal(out[:, 40:], img[:, 40:])  # far from the mask: untouched
    assert np.array_equal(denoise_where(img, mask, 0.0), img)


def test_transparent_shadows_light_the_bench_behind_glass_smoothly_and_caustics_do_not() -> None:
    """A glass ball between a small panel and a diffuse wall: its shadow is lit through it without speckle."""
    import trimesh

    from transgrasp.core.transform import RigidTransform
    from transgrasp.synth.render import Lighting, RenderPiece, render_views

    select_variant()
    intr = d435_intrinsics(64, 48)
    cam = RigidTransform(np.eye(3), np.zeros(3), from_frame="cam", to_frame="world")
    wall = RenderPiece("wall", 0, np.array([[-1, -1, 1.0], [1, -1, 1.0], [1, 1, 1.0], [-1, 1, 1.0]]),
                       np.array([[0, 2, 1], [0, 3, 2]]), {"type": "diffuse"})  # faces the camera (-z)
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.06)
    ball.apply_translation([0.15, 0.0, 0.75])
    glass = RenderPiece("ball", 1, np.asarray(ball.vertices), np.asarray(ball.faces),
                        {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}, see_through=True)
    T_panel = np.diag([1.0, -1.0, -1.0, 1.0])  # emits along world +z, towards the wall
    T_panel[:3, 3] = [0.3, 0.0, 0.3]
    light = Lighting(np.zeros((8, 16, 3), dtype=np.float32), 1.0, [(T_panel, (0.03, 0.03), np.full(3, 50.0))])
    out = {}
    for caustics in (False, True):
        rgb, _ = render_views([wall, glass], light, intr, cam, spp=16, seed=1, max_depth=8, rr_depth=8,
                              caustics=caustics)
        out[caustics] = rgb[..., 1]
    shade = out[False][21:27, 33:39]  # the wall in the ball's shadow (straight line panel - ball - wall)
    lit = out[False][21:27, 50:56]  # the wall beside it, seen directly and lit directly
    assert 0.2 * lit.mean() < shade.mean() < lit.mean()  # dimmed by the two Fresnel crossings, not black
    cv_lit = lit.std() / lit.mean()  # the area light's own sampling noise at 16 spp
    assert shade.std() / shade.mean() < 1.5 * cv_lit
    physical = out[True][21:27, 33:39]
    assert physical.std() / max(physical.mean(), 1e-6) > 5 * cv_lit  # the speckle it avoids
    assert np.allclose(out[True][21:27, 50:56].mean(), lit.mean(), rtol=0.05)


def test_the_cli_refuses_a_bad_range_before_writing(tmp_path) -> None:
    from transgrasp.cli import main

    code = main(["synth", "--out", str(tmp_path / "ds"), "--scenes", "1", "--resolution", "16x12",
                 "--set", "scene.plastic_ior_range=[1.6,1.5]"])
    assert code == 2  # bad input
    assert not (tmp_path / "ds").exists()
