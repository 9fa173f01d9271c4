"""The JIT path tracer (analytic absorption, kernel reuse, determinism) and the firefly filter."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.camera import d435_intrinsics
from transgrasp.synth.config import SynthConfig
from transgrasp.synth.generate import generate_sample
from transgrasp.synth.imaging import remove_fireflies
from transgrasp.synth.render import Lighting, RenderPiece, render_views, select_variant


def _smooth_image(h: int = 40, w: int = 50) -> np.ndarray:
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    base = 0.2 + 0.3 * xx / w + 0.1 * np.sin(yy / 6.0)
    return np.stack([base, 0.8 * base, 0.5 * base + 0.05], axis=-1).astype(np.float32)


def test_firefly_filter_removes_isolated_spikes_and_leaves_the_rest() -> None:
    img = _smooth_image()
    same, n = remove_fireflies(img)
    assert n == 0 and np.array_equal(same, img)  # a smooth image is returned unchanged
    spiky = img.copy()
    spots = [(5, 7), (20, 30), (33, 44), (10, 40)]
    for y, x in spots:
        spiky[y, x] *= 25.0  # one sample of huge weight in that pixel
    spiky[25:28, 10] *= 25.0  # a real 1-px wide highlight line, three pixels long: not a firefly
    out, n = remove_fireflies(spiky)
    assert n == len(spots)  # each of the line's pixels has a bright neighbour: they stay
    for y, x in spots:
        assert np.allclose(out[y, x], img[y, x], rtol=0.06)  # back to the neighbourhood's level
    assert np.array_equal(out[25:28, 10], spiky[25:28, 10])
    untouched = np.ones(img.shape[:2], dtype=bool)
    for y, x in spots:
        untouched[y, x] = False
    assert np.array_equal(out[untouched], spiky[untouched])
    with pytest.raises(InputError, match="ratio"):
        remove_fireflies(img, ratio=1.0)


def _cam() -> RigidTransform:
    return RigidTransform(np.eye(3), np.zeros(3), from_frame="cam", to_frame="world")


def test_absorbing_liquid_transmits_beer_lambert() -> None:
    """A 10 cm cube of liquid (index-matched interfaces: no refraction, no Fresnel) in front of a white sky."""
    select_variant()
    intr = d435_intrinsics(64, 48)
    cube = trimesh.creation.box([0.1, 0.1, 0.1])
    cube.apply_translation([0.0, 0.0, 0.5])
    sigma = np.array([10.0, 20.0, 0.0])  # 1/m
    piece = RenderPiece("liquid", 1, np.asarray(cube.vertices), np.asarray(cube.faces),
                        {"type": "dielectric", "int_ior": 1.0, "ext_ior": 1.0}, medium={"sigma_a_per_m": sigma},
                        see_through=True)
    sky = Lighting(np.ones((8, 16, 3), dtype=np.float32), 1.0, [])
    rgb, gt = render_views([piece], sky, intr, _cam(), spp=16, seed=3, max_depth=6, rr_depth=6)
    vv, uu = np.mgrid[20:28, 28:36]
    stretch = np.sqrt(1 + ((uu - intr.cx) / intr.fx) ** 2 + ((vv - intr.cy) / intr.fy) ** 2)  # oblique rays: longer
    expected = np.exp(-sigma[None, None, :] * 0.1 * stretch[..., None])  # about (0.368, 0.135, 1.0)
    assert np.allclose(rgb[20:28, 28:36], expected, rtol=5e-4)
    assert np.allclose(rgb[2, 2], 1.0, rtol=2e-3)  # the sky beside the cube
    assert (gt.instance_ids[20:28, 28:36] == 1).all()


def _small_cfg() -> SynthConfig:
    cfg = SynthConfig()
    cfg.render.spp = 4
    cfg.scene.clutter_vessels = (2, 4)
    cfg.scene.clutter_distractors = (1, 2)
    cfg.scene.texture_size = 32
    return cfg


def test_scenes_of_a_run_share_one_compiled_kernel() -> None:
    import drjit as dr

    select_variant()
    cfg = _small_cfg()
    generate_sample(cfg, seed=3, index=0, scenario="clutter", width=32, height=24)  # pool, first kernel
    largest = []
    for k in (1, 2, 3):
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
            s = generate_sample(cfg, seed=3, index=k, scenario="clutter", width=32, height=24)
            hist = [h for h in dr.kernel_history() if h.get("type") == dr.KernelType.JIT]
        largest.append(max(hist, key=lambda h: h["operation_count"])["hash"])
        assert len(s.meta["objects"]) >= 3
    assert len(set(largest)) == 1  # different objects, textures, lights and camera: the same program


def test_render_is_the_same_for_any_thread_count() -> None:
    import drjit as dr

    select_variant()
    cfg = _small_cfg()
    before = dr.thread_count()
    try:
        out = []
        for threads in (1, 3):
            dr.set_thread_count(threads)
            s = generate_sample(cfg, seed=5, index=1, scenario="clutter", width=48, height=36)
            out.append(s.rgb)
    finally:
        dr.set_thread_count(before)
    assert np.array_equal(out[0], out[1])
