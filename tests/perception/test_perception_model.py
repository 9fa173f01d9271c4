"""The detector: Table I presets, inference output, bad input, checkpoints and backbone weights."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from det_toys import ellipse_sample, tiny_config
from torchvision.models import resnet18, resnet34

from transgrasp.checkpoint import save_weights
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.core.instances import Instances
from transgrasp.perception import Segmenter, build_detector, variant_name
from transgrasp.perception.data import example_from_sample, example_to_tensors
from transgrasp.training.det import load_run_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.mark.parametrize("variant", ["baseline", "attention", "edge", "full"])
def test_each_ablation_preset_runs_forward_backward_at_128(variant):
    cfg = load_run_config(
        [CONFIGS / "det_lite.yaml", CONFIGS / f"det_variant_{variant}.yaml"],
        ["model.min_size=128", "model.max_size=128"],
    ).model
    assert variant_name(cfg) == variant
    model = build_detector(cfg).train()
    sample = ellipse_sample(3, size=128)
    image, target = example_to_tensors(example_from_sample(sample))
    losses = model([image], [target])
    expected = {"loss_classifier", "loss_box_reg", "loss_mask", "loss_objectness", "loss_rpn_box_reg"}
    assert set(losses) == expected | ({"loss_edge"} if cfg.edge.enabled else set())
    total = sum(losses.values())
    total.backward()
    assert torch.isfinite(total)
    grads = {n: p.grad for n, p in model.named_parameters() if p.requires_grad}
    assert all(g is not None and torch.isfinite(g).all() for g in grads.values())
    assert any(n.startswith("roi_heads.edge_branch.") for n in grads) == cfg.edge.enabled
    assert any(n.startswith("backbone.attention.") for n in grads) == cfg.attention.enabled
    assert float(grads["backbone.body.body.conv1.weight"].abs().sum()) > 0


def test_inference_returns_instances_at_any_input_size(tiny_cfg):
    seg = Segmenter.from_config(tiny_cfg)
    seg.config.score_threshold = 0.0  # an untrained net: keep whatever it finds
    rgb = np.random.default_rng(0).integers(0, 255, (47, 90, 3)).astype(np.uint8)
    inst = seg(rgb)
    assert isinstance(inst, Instances)
    assert inst.image_size == (47, 90) and inst.masks.shape[1:] == (47, 90)
    assert len(inst) > 0 and inst.masks.dtype == bool
    assert inst.edge_map.dtype == np.float32 and inst.edge_map.min() >= 0 and inst.edge_map.max() <= 1
    assert inst.edge_map.max() > 0
    assert np.all(inst.boxes[:, 2] <= 90 + 1e-3) and np.all(inst.boxes[:, 3] <= 47 + 1e-3)
    # nothing above threshold: an empty result with a zero edge map of the input size
    seg.config.score_threshold = 1.01
    empty = seg(rgb)
    assert len(empty) == 0 and empty.edge_map.shape == (47, 90) and empty.edge_map.max() == 0


def test_inference_drops_low_scores_before_pasting_and_keeps_the_same_detections(tiny_cfg):
    """predict() raises the RoI heads' score threshold to the returned one while it runs (no full-size masks pasted
    for detections it would drop): the detections are those of the model at its own threshold, filtered after."""
    from transgrasp.perception.data import model_input
    from transgrasp.perception.inference import detections_to_instances

    torch.manual_seed(1)  # an initialisation whose scores are not all tied
    seg = Segmenter.from_config(tiny_cfg)
    rgb = np.random.default_rng(3).integers(0, 255, (64, 96, 3)).astype(np.uint8)
    heads = seg.model.roi_heads
    low = heads.score_thresh
    with torch.no_grad():
        raw = seg.model([model_input(rgb, None, None, "rgb")])[0]
    scores = raw["scores"].numpy()
    distinct = np.unique(scores)
    assert len(distinct) >= 4, "the untrained net should give several low-scored detections to filter"
    # exactly one of the scores: kept (>=), although torchvision's own filter keeps only scores above its threshold
    seg.config.score_threshold = float(distinct[len(distinct) // 2])
    expected = detections_to_instances(raw, (64, 96), seg.config.score_threshold, seg.config.mask_threshold)
    got = seg(rgb)
    assert heads.score_thresh == low  # restored
    assert 0 < len(got) < len(scores) and len(got) == len(expected)
    np.testing.assert_allclose(got.boxes, expected.boxes, atol=1e-4)
    np.testing.assert_allclose(got.scores, expected.scores, atol=1e-6)
    assert np.array_equal(got.masks, expected.masks)
    # the mask head's batch is smaller: its float rounding may differ in the last bits, nothing more
    np.testing.assert_allclose(got.edge_map, expected.edge_map, atol=1e-5)


def test_wrong_channel_count_is_a_clear_error(tiny_cfg):
    seg = Segmenter.from_config(tiny_cfg)
    with pytest.raises(InputError, match=r"\(H, W, 3\).*alpha"):
        seg(np.zeros((32, 32, 4), np.uint8))
    with pytest.raises(InputError, match="grey"):
        seg(np.zeros((32, 32), np.uint8))
    with pytest.raises(InputError, match=r"\(3, H, W\)"):
        seg.model([torch.zeros(1, 32, 32)])


def test_empty_annotations_train_without_error(tiny_cfg):
    model = build_detector(tiny_cfg).train()
    empty = ellipse_sample(1, n_objects=0)
    image, target = example_to_tensors(example_from_sample(empty))
    assert target["boxes"].shape == (0, 4) and target["masks"].shape == (0, 64, 64)
    losses = model([image], [target])
    sum(losses.values()).backward()
    assert losses["loss_mask"].item() == 0.0 and losses["loss_edge"].item() == 0.0
    assert losses["loss_objectness"].item() > 0


def test_checkpoint_of_wrong_architecture_names_the_mismatch(tmp_path, tiny_cfg):
    full = build_detector(tiny_cfg)
    (tmp_path / "run").mkdir()
    save_weights(full, tmp_path / "run" / "model.safetensors")
    import yaml

    from transgrasp.core.config import to_dict

    baseline_cfg = tiny_config(variant_edge=False, variant_attention=False)
    (tmp_path / "run" / "config.yaml").write_text(yaml.safe_dump({"model": to_dict(baseline_cfg)}))
    with pytest.raises(CheckpointError) as err:
        Segmenter.from_pretrained(tmp_path / "run")
    msg = str(err.value)
    assert "unexpected key(s) in the file" in msg and "backbone.attention.0.channel.mlp.0.weight" in msg
    assert "roi_heads.mask_predictor.conv5_mask.weight (40, 32, 2, 2) vs model (32, 32, 2, 2)" in msg
    # the matching config loads, and predictions equal the saved model's
    (tmp_path / "run" / "config.yaml").write_text(yaml.safe_dump({"model": to_dict(tiny_cfg)}))
    seg = Segmenter.from_pretrained(tmp_path / "run")
    x = torch.rand(3, 64, 64)
    full.eval()
    with torch.no_grad():
        torch.testing.assert_close(seg.model([x])[0]["scores"], full([x])[0]["scores"])


def test_backbone_weights_load_from_local_torchvision_file(tmp_path, tiny_cfg):
    ref = resnet18(weights=None)
    torch.save(ref.state_dict(), tmp_path / "resnet18.pth")
    auto = dataclasses.replace(tiny_cfg, backbone=dataclasses.replace(tiny_cfg.backbone, norm="auto"))
    model = build_detector(auto, backbone_weights=tmp_path / "resnet18.pth")
    body = model.backbone.body.body
    torch.testing.assert_close(body.layer3[1].conv2.weight, ref.layer3[1].conv2.weight)
    torch.testing.assert_close(body.bn1.running_var, ref.bn1.running_var)
    assert type(body.bn1).__name__ == "FrozenBatchNorm2d"
    torch.save(resnet34(weights=None).state_dict(), tmp_path / "resnet34.pth")
    with pytest.raises(CheckpointError, match=r"ResNet-18.*missing|unexpected key\(s\).*layer1\.2"):
        build_detector(auto, backbone_weights=tmp_path / "resnet34.pth")
    with pytest.raises(InputError, match="frozen_bn"):
        build_detector(tiny_cfg, backbone_weights=tmp_path / "resnet18.pth")  # norm=gn cannot take BN weights


def test_no_shipped_weights_message():
    from transgrasp.perception.inference import SHIPPED_WEIGHTS

    if (SHIPPED_WEIGHTS / "model.safetensors").is_file():
        assert len(Segmenter.from_pretrained().config.mask_layers) > 0
    else:
        with pytest.raises(CheckpointError, match="transgrasp train det"):
            Segmenter.from_pretrained()


def test_network_with_no_detections_returns_empty_instances(tiny_cfg):
    tiny_cfg.box_score_thresh = 1.0  # the network itself keeps nothing
    seg = Segmenter.from_config(tiny_cfg)
    inst = seg(np.zeros((40, 50, 3), np.uint8))
    assert len(inst) == 0 and inst.masks.shape == (0, 40, 50) and inst.edge_map.shape == (40, 50)
    assert seg.predict([]) == []
