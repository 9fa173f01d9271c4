"""The RGB-D detector variant (issue #13): depth channels, depth-consistent augmentation, the 6-channel stem and
its zero-widened RGB weights, the errors for missing depth, photometric augmentation, training and the CLI."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from det_toys import TOY_K, TOY_NORMAL, ellipse_sample, plane_depth, rgbd_sample, tiny_config

from transgrasp.checkpoint import expand_input_channels, load_weights, save_weights
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.evaluation.det import predict_dataset
from transgrasp.perception import DetModelConfig, Segmenter, build_detector
from transgrasp.perception.data import (
    DEPTH_SCALE_M,
    HEIGHT_SCALE_M,
    PLANE_MIN_PIXELS,
    AugmentConfig,
    DetExample,
    augment_example,
    depth_channels,
    example_from_sample,
    example_to_tensors,
    model_input,
)
from transgrasp.perception.model import CONV1_KEY
from transgrasp.training import TrainConfig, fit
from transgrasp.training.config import OptimConfig, ScheduleConfig
from transgrasp.training.det import DetRunConfig, DetTask, load_run_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
GEOMETRY_ONLY = dict(brightness=0.0, contrast=0.0, saturation=0.0, white_balance_prob=0.0, blur_prob=0.0,
                     noise_prob=0.0, jpeg_prob=0.0)


def rgbd_config(**kw) -> DetModelConfig:
    return dataclasses.replace(tiny_config(**kw), input_channels="rgbd")


# ----------------------------------------------------------------------------------------------- depth channels
def test_depth_channels_of_a_tilted_bench_with_a_box_and_a_hole():
    """Bench 0.6 m below the camera, tilted; a box 8 cm tall; a patch of missing depth. By hand: the height
    channel is 0.08 / HEIGHT_SCALE_M on the box, 0 on the bench and in the hole; depth / 2; validity."""
    K = CameraIntrinsics(80.0, 80.0, 39.5, 29.5, 80, 60)
    depth = plane_depth(K, TOY_NORMAL, 0.6)
    box = np.zeros(depth.shape, bool)
    box[20:35, 30:50] = True
    depth[box] = plane_depth(K, TOY_NORMAL, 0.6, height_m=0.08)[box]
    hole = np.zeros(depth.shape, bool)
    hole[40:50, 5:20] = True
    depth[hole] = 0.0
    ch = depth_channels(depth, K)
    assert ch.shape == (3, 60, 80) and ch.dtype == np.float32
    np.testing.assert_allclose(ch[0], np.clip(depth / DEPTH_SCALE_M, 0, 1), atol=1e-7)
    assert np.array_equal(ch[1], (~hole).astype(np.float32))
    np.testing.assert_allclose(ch[2][box], 0.08 / HEIGHT_SCALE_M, atol=2e-4)  # 0.05 mm
    bench = ~box & ~hole
    np.testing.assert_allclose(ch[2][bench], 0.0, atol=2e-4)
    assert np.all(ch[2][hole] == 0.0)
    # a 3x3 camera matrix works as well as CameraIntrinsics; the result is deterministic
    assert np.array_equal(depth_channels(depth, K.K), ch)
    # heights beyond the scale are clipped to +-1
    far = depth.copy()
    far[box] = plane_depth(K, TOY_NORMAL, 0.6, height_m=0.4)[box]
    assert np.allclose(depth_channels(far, K)[2][box], 1.0)


def test_plane_fit_subsamples_large_images_and_survives_a_grid_aliased_mask():
    """A large image is fitted on a pixel grid; valid pixels only in odd columns dodge that grid (the fit then
    strides over all of them): the bench is found either way."""
    K = CameraIntrinsics(300.0, 300.0, 199.5, 149.5, 400, 300)
    depth = plane_depth(K, TOY_NORMAL, 0.6)
    assert np.abs(depth_channels(depth, K)[2]).max() < 1e-3
    odd = depth.copy()
    odd[:, ::2] = 0.0
    odd[150:] = 0.0  # 30000 valid pixels, grid step 2: the grid sees only even columns, all missing
    ch = depth_channels(odd, K)
    assert ch[1].sum() == 150 * 200 and np.abs(ch[2][odd > 0]).max() < 1e-3


def test_height_channel_is_zero_without_a_plane_fit():
    """Too few valid pixels, or only collinear ones (one image row): no plane, so no height (all 0)."""
    K = CameraIntrinsics(80.0, 80.0, 39.5, 29.5, 80, 60)
    full = plane_depth(K, TOY_NORMAL, 0.6)
    few = np.zeros_like(full)
    few.flat[: PLANE_MIN_PIXELS - 1] = 0.7  # the first rows: below the minimum
    ch = depth_channels(few, K)
    assert np.all(ch[2] == 0) and ch[1].sum() == PLANE_MIN_PIXELS - 1 and np.allclose(ch[0][few > 0], 0.35)
    row = np.zeros((60, 400), np.float32)
    row[30] = 0.8  # 400 valid pixels, all on one ray plane line: collinear points
    ch = depth_channels(row, CameraIntrinsics(80.0, 80.0, 199.5, 29.5, 400, 60))
    assert np.all(ch[2] == 0) and ch[1].sum() == 400
    assert np.all(depth_channels(np.zeros((60, 80), np.float32), K) == 0)
    with pytest.raises(InputError, match="intrinsics are for 64x64"):
        depth_channels(full, TOY_K)


# ------------------------------------------------------------------------------------------------- augmentation
def _labelled_depth_example() -> DetExample:
    """Each instance's pixels hold depth 0.5 + 0.1 k, the background 1.0: alignment is checkable per pixel."""
    ex = example_from_sample(rgbd_sample(5))
    depth = np.full(ex.rgb.shape[:2], 1.0, np.float32)
    for k, m in enumerate(ex.masks):
        depth[m] = 0.5 + 0.1 * (k + 1)
    assert len(ex.masks) == 2 and not (ex.masks[0] & ex.masks[1]).any()
    return ex._replace(depth=depth)


@pytest.mark.parametrize("scale", [(1.0, 1.0), (0.6, 0.8), (1.3, 1.5)])
def test_flip_and_zoom_keep_depth_aligned_with_the_masks(scale):
    ex = _labelled_depth_example()
    for seed in range(4):
        cfg = AugmentConfig(hflip_prob=0.5, scale_range=scale, min_mask_pixels=1, **GEOMETRY_ONLY)
        out = augment_example(ex, cfg, np.random.default_rng(seed))
        assert out.depth.shape == (64, 64) and out.depth.dtype == np.float32
        assert out.intrinsics.shape == (64, 64)
        for k in range(len(out.masks)):  # every instance pixel carries its own depth, exactly (nearest neighbour)
            assert np.all(out.depth[out.masks[k]] == np.float32(0.5 + 0.1 * (k + 1)))
        union = out.masks.any(0)
        rest = out.depth[~union]
        assert set(np.unique(rest).tolist()) <= {0.0, 1.0}  # background, or 0 (missing) in the padding
        if scale[1] >= 1.0:
            assert np.all(rest == 1.0)  # zooming in crops: no padding
        else:
            assert (rest == 0.0).sum() >= 64 * 64 * (1 - scale[1] ** 2) - 2 * 64


def test_flip_only_mirrors_depth_and_intrinsics_exactly():
    ex = example_from_sample(rgbd_sample(2))
    out = augment_example(ex, AugmentConfig(hflip_prob=1.0, scale_range=(1.0, 1.0), **GEOMETRY_ONLY),
                          np.random.default_rng(0))
    assert np.array_equal(out.depth, ex.depth[:, ::-1]) and np.array_equal(out.masks, ex.masks[:, :, ::-1])
    assert out.intrinsics.cx == 63 - ex.intrinsics.cx and out.intrinsics.fx == ex.intrinsics.fx


@pytest.mark.parametrize("scale", [0.7, 1.3])
def test_augmented_intrinsics_keep_the_geometry(scale):
    """After flip + zoom the height channel still finds the box 8 cm above the bench: depth and intrinsics
    moved together (a mirrored, zoomed camera sees the same scene)."""
    K = TOY_K
    depth = plane_depth(K, TOY_NORMAL, 0.6)
    box = np.zeros((64, 64), bool)
    box[20:40, 22:42] = True
    depth[box] = plane_depth(K, TOY_NORMAL, 0.6, height_m=0.08)[box]
    rgb = np.zeros((64, 64, 3), np.uint8)
    ex = DetExample(rgb, box[None], np.ones(1, np.int64), depth, K)
    out = augment_example(ex, AugmentConfig(hflip_prob=1.0, scale_range=(scale, scale), **GEOMETRY_ONLY),
                          np.random.default_rng(3))
    height = depth_channels(out.depth, out.intrinsics)[2] * HEIGHT_SCALE_M
    inner = out.masks[0] & (out.depth > 0)
    # nearest-neighbour depth at a slightly shifted ray: within a few millimetres
    assert inner.sum() > 100 and np.abs(height[inner] - 0.08).max() < 0.005
    bench = ~out.masks[0] & (out.depth > 0)
    assert np.abs(height[bench]).max() < 0.005


def test_photometric_augmentation_is_seeded_and_touches_only_rgb():
    ex = example_from_sample(rgbd_sample(1))
    every = AugmentConfig(hflip_prob=0.0, scale_range=(1.0, 1.0), brightness=0.0, contrast=0.0, saturation=0.0,
                          white_balance_prob=1.0, blur_prob=1.0, noise_prob=1.0, jpeg_prob=1.0)
    a = augment_example(ex, every, np.random.default_rng(11))
    b = augment_example(ex, every, np.random.default_rng(11))
    c = augment_example(ex, every, np.random.default_rng(12))
    assert np.array_equal(a.rgb, b.rgb) and not np.array_equal(a.rgb, c.rgb)
    assert a.rgb.dtype == np.uint8 and a.rgb.shape == ex.rgb.shape and not np.array_equal(a.rgb, ex.rgb)
    assert np.array_equal(a.depth, ex.depth) and np.array_equal(a.masks, ex.masks) and a.intrinsics == ex.intrinsics
    off = dataclasses.replace(every, white_balance_prob=0.0, blur_prob=0.0, noise_prob=0.0, jpeg_prob=0.0)
    assert np.array_equal(augment_example(ex, off, np.random.default_rng(11)).rgb, ex.rgb)
    # each step alone changes the image; JPEG keeps the channel order (a red image stays red)
    for name in ("white_balance_prob", "blur_prob", "noise_prob", "jpeg_prob"):
        one = dataclasses.replace(off, **{name: 1.0})
        assert not np.array_equal(augment_example(ex, one, np.random.default_rng(0)).rgb, ex.rgb), name
    red = ex._replace(rgb=np.tile(np.array([200, 20, 20], np.uint8), (64, 64, 1)))
    jpeg = augment_example(red, dataclasses.replace(off, jpeg_prob=1.0), np.random.default_rng(0)).rgb
    assert np.abs(jpeg.astype(int) - red.rgb).max() <= 8
    with pytest.raises(InputError, match="jpeg_quality"):
        augment_example(ex, dataclasses.replace(off, jpeg_quality=(0, 101)), np.random.default_rng(0))
    with pytest.raises(InputError, match="noise_prob"):
        augment_example(ex, dataclasses.replace(off, noise_prob=1.5), np.random.default_rng(0))


def test_examples_carry_the_raw_depth_never_the_ground_truth():
    s = rgbd_sample(3)
    ex = example_from_sample(s)
    assert np.array_equal(ex.depth, s.depth_raw_m) and not np.array_equal(ex.depth, s.depth_gt_m)
    assert ex.intrinsics == s.intrinsics
    image, _ = example_to_tensors(ex, "rgbd")
    assert image.shape == (6, 64, 64)
    torch.testing.assert_close(image[3:], torch.from_numpy(depth_channels(s.depth_raw_m, s.intrinsics)))
    assert example_to_tensors(ex)[0].shape == (3, 64, 64)  # the RGB path ignores the depth
    assert example_from_sample(ellipse_sample(0)).depth is None


# --------------------------------------------------------------------------------------------------- the model
def test_rgbd_model_widens_the_stem_and_checks_the_channel_count():
    model = build_detector(rgbd_config()).eval()
    assert model.backbone.body.body.conv1.weight.shape[1] == 6 and model.in_channels == 6
    assert list(model.transform.image_mean[3:]) == [0.0, 0.0, 0.0] and list(model.transform.image_std[3:]) == [1.0] * 3
    with torch.no_grad():
        model([torch.rand(6, 40, 56)])  # the transform resizes any channel count
        with pytest.raises(InputError, match=r"\(6, H, W\).*depth_channels"):
            model([torch.rand(3, 40, 56)])
    with pytest.raises(InputError, match=r"\(3, H, W\)"):
        build_detector(tiny_config()).eval()([torch.rand(6, 40, 56)])
    frozen = rgbd_config()
    frozen.backbone.trainable_layers = 3
    with pytest.raises(InputError, match="trainable_layers=5"):
        build_detector(frozen)
    bad = dataclasses.replace(tiny_config(), input_channels="rgba")
    with pytest.raises(InputError, match="input_channels"):
        build_detector(bad)


def test_rgb_weights_widened_into_the_rgbd_model_give_identical_outputs(tmp_path):
    """Zero weights on the depth channels: the RGB-D model starts as exactly the RGB model."""
    rgb_model = build_detector(tiny_config()).eval()
    save_weights(rgb_model, tmp_path / "rgb.safetensors")
    torch.manual_seed(123)  # a different random init, overwritten by the load
    rgbd_model = build_detector(rgbd_config()).eval()
    load_weights(rgbd_model, tmp_path / "rgb.safetensors", widen=(CONV1_KEY,))
    w = rgbd_model.backbone.body.body.conv1.weight
    assert torch.equal(w[:, :3], rgb_model.backbone.body.body.conv1.weight) and torch.all(w[:, 3:] == 0)
    s = rgbd_sample(4)
    rgb_in = model_input(s.rgb)
    rgbd_in = model_input(s.rgb, s.depth_raw_m, s.intrinsics, "rgbd")
    assert torch.equal(rgbd_in[:3], rgb_in) and rgbd_in[3:].abs().sum() > 0
    with torch.no_grad():
        a, b = rgb_model([rgb_in])[0], rgbd_model([rgbd_in])[0]
    assert len(a["scores"]) > 0
    for key in ("boxes", "scores", "labels", "masks", "edges"):
        torch.testing.assert_close(b[key], a[key])


def test_widening_touches_only_the_named_weight_and_only_its_input_channels(tmp_path):
    rgb = build_detector(tiny_config())
    rgbd = build_detector(rgbd_config())
    with pytest.raises(CheckpointError, match=r"conv1\.weight \(64, 3, 7, 7\) vs model \(64, 6, 7, 7\)"):
        load_weights(rgbd, rgb.state_dict())  # not asked to widen: a mismatch, as always
    other = build_detector(tiny_config(variant_edge=False))
    with pytest.raises(CheckpointError, match=r"missing from the file: roi_heads\.edge_branch"):
        load_weights(rgbd, other.state_dict(), widen=(CONV1_KEY,))
    with pytest.raises(CheckpointError, match=r"\(64, 6, 7, 7\) vs model \(64, 3, 7, 7\)"):
        load_weights(rgb, rgbd.state_dict(), widen=(CONV1_KEY,))  # narrowing is never done
    state = rgb.state_dict()
    state[CONV1_KEY] = torch.zeros(64, 3, 5, 5)
    with pytest.raises(CheckpointError, match=r"\(64, 3, 5, 5\) vs model \(64, 6, 7, 7\)"):
        load_weights(rgbd, state, widen=(CONV1_KEY,))
    load_weights(rgbd, rgbd.state_dict(), widen=(CONV1_KEY,))  # an RGB-D checkpoint loads as it is
    with pytest.raises(CheckpointError, match="cannot widen"):
        expand_input_channels(torch.zeros(4, 6, 3, 3), 3)


def test_backbone_weights_fill_the_rgb_part_of_the_widened_stem(tmp_path):
    from torchvision.models import resnet18

    ref = resnet18(weights=None)
    torch.save(ref.state_dict(), tmp_path / "resnet18.pth")
    cfg = rgbd_config()
    cfg.backbone.norm = "auto"
    conv1 = build_detector(cfg, backbone_weights=tmp_path / "resnet18.pth").backbone.body.body.conv1.weight
    assert torch.equal(conv1[:, :3], ref.conv1.weight) and torch.all(conv1[:, 3:] == 0) and conv1.requires_grad


# -------------------------------------------------------------------------------------------- missing depth
def test_missing_depth_is_a_clear_error():
    seg = Segmenter.from_config(rgbd_config())
    assert seg.wants_depth and not Segmenter.from_config(tiny_config()).wants_depth
    s = rgbd_sample(0)
    with pytest.raises(InputError, match=r"input_channels=rgbd.*depth"):
        seg(s.rgb)
    with pytest.raises(InputError, match="one each"):
        seg.predict([s.rgb, s.rgb], [s.depth_raw_m], [s.intrinsics])
    with pytest.raises(InputError, match="register"):
        seg(s.rgb, s.depth_raw_m[:32], s.intrinsics)
    seg.config.score_threshold = 0.0
    inst = seg(s.rgb, s.depth_raw_m, s.intrinsics)
    assert inst.image_size == (64, 64)
    rgb_seg = Segmenter.from_config(tiny_config())
    assert rgb_seg(s.rgb, s.depth_raw_m, s.intrinsics).image_size == (64, 64)  # an RGB model ignores depth
    with pytest.raises(InputError, match="no raw depth"):
        predict_dataset(seg.model, [ellipse_sample(0)], seg.config, seg.device)
    task = DetTask(DetRunConfig(model=rgbd_config()), [ellipse_sample(0)])
    with pytest.raises(InputError, match="no raw depth or intrinsics"):
        task.augment(ellipse_sample(0), np.random.default_rng(0))


# ------------------------------------------------------------------------------------------------- training
def test_rgbd_training_from_rgb_weights_runs(tmp_path):
    """Two steps of an RGB-D run started (--init) from a one-step RGB run, with evaluation on RGB-D samples."""
    from transgrasp.core.config import to_dict

    data = [rgbd_sample(i) for i in range(4)]
    train = TrainConfig(max_steps=1, batch_size=2, seed=0, device="cpu", checkpoint_every_steps=100,
                        optim=OptimConfig(name="sgd", lr=0.01), schedule=ScheduleConfig(name="constant"))
    rgb_cfg = DetRunConfig(model=tiny_config(), train=train)
    fit(DetTask(rgb_cfg, data), train, tmp_path / "rgb", progress=False)
    train2 = dataclasses.replace(train, max_steps=2)
    cfg = DetRunConfig(model=rgbd_config(), train=train2)
    res = fit(DetTask(cfg, data, val_data=data[:2]), train2, tmp_path / "rgbd", progress=False,
              init_weights=tmp_path / "rgb", run_config=to_dict(cfg))
    assert res.step == 2 and all(np.isfinite(res.losses)) and res.evals and "ap_mask" in res.evals[-1]
    seg = Segmenter.from_pretrained(tmp_path / "rgbd")
    assert seg.wants_depth and seg.model.backbone.body.body.conv1.weight[:, 3:].abs().sum() > 0  # it learned


def test_rgbd_config_and_cli_train_from_rgb_run(tmp_path, capsys, monkeypatch):
    import yaml

    monkeypatch.setenv("COLUMNS", "200")  # rich wraps the table to the terminal width

    from transgrasp.cli import main
    from transgrasp.core.config import to_dict
    from transgrasp.datasets.synthetic import write_sample

    cfg = load_run_config([CONFIGS / "det_lite_rgbd.yaml"])
    assert cfg.model.input_channels == "rgbd" and load_run_config([CONFIGS / "det_lite.yaml"]).model.input_channels \
        == "rgb"
    for i in range(3):
        s = rgbd_sample(200 + i)
        ids = np.zeros((64, 64), np.uint16)
        for k, m in enumerate(s.masks):
            ids[m] = k + 1
        write_sample(tmp_path / "data", f"{i:06d}", rgb=s.rgb, depth_raw_m=s.depth_raw_m, depth_gt_m=s.depth_gt_m,
                     normals_gt=np.full((64, 64, 3), np.nan, np.float32), instance_ids=ids,
                     meta={"intrinsics": TOY_K.to_dict(),
                           "objects": [{"id": k + 1, "type": "beaker", "transparent": True}
                                       for k in range(len(s.masks))]})
    rgb = DetRunConfig(model=tiny_config())
    rgb.train = TrainConfig(max_steps=1, batch_size=2, device="cpu")
    rgb.data.val_fraction = 0.0
    (tmp_path / "rgb.yaml").write_text(yaml.safe_dump(to_dict(rgb)))
    (tmp_path / "rgbd.yaml").write_text("model: {input_channels: rgbd}\n")
    common = ["--data", str(tmp_path / "data"), "--no-progress"]
    assert main(["train", "det", "--config", str(tmp_path / "rgb.yaml"), "--out", str(tmp_path / "r1"), *common]) == 0
    assert main(["train", "det", "--config", str(tmp_path / "rgb.yaml"), "--config", str(tmp_path / "rgbd.yaml"),
                 "--init", str(tmp_path / "r1"), "--out", str(tmp_path / "r2"), "--set", "train.max_steps=2",
                 *common]) == 0
    assert "2/2 steps" in capsys.readouterr().out
    assert main(["eval", "det", "--weights", str(tmp_path / "r1"), str(tmp_path / "r2"), "--data",
                 str(tmp_path / "data"), "--out", str(tmp_path / "t.json")]) == 0
    assert "Ours (full method) RGB-D" in capsys.readouterr().out
    table = json.loads((tmp_path / "t.json").read_text())
    assert set(table) == {"full", "full+rgbd"}
    assert all(0.0 <= v <= 100.0 for row in table.values() for v in row.values())
