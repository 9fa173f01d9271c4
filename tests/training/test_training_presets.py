"""The paper's two-stage protocol and the Table I variants as config presets."""

from __future__ import annotations

from pathlib import Path

import pytest

from transgrasp.perception import variant_name
from transgrasp.training.det import load_run_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_two_stage_protocol_presets():
    pre = load_run_config([CONFIGS / "det_r101.yaml", CONFIGS / "train_det_pretrain.yaml"])
    ft = load_run_config([CONFIGS / "det_r101.yaml", CONFIGS / "train_det_finetune.yaml"])
    assert (pre.train.epochs, pre.train.optim.lr, pre.data.kind) == (20, 0.002, "trans10k")
    assert (ft.train.epochs, ft.train.optim.lr) == (10, 0.0002)
    assert pre.model.backbone.depth == ft.model.backbone.depth == 101
    assert variant_name(pre.model) == "full"


@pytest.mark.parametrize("variant", ["baseline", "attention", "edge", "full"])
def test_variant_layers_switch_only_the_two_parts(variant):
    base = load_run_config([CONFIGS / "det_lite.yaml"])
    layered = load_run_config([CONFIGS / "det_lite.yaml", CONFIGS / f"det_variant_{variant}.yaml"])
    assert variant_name(layered.model) == variant
    layered.model.attention.enabled = base.model.attention.enabled
    layered.model.edge.enabled = base.model.edge.enabled
    assert layered == base


def test_later_files_and_overrides_win(tmp_path):
    extra = tmp_path / "x.yaml"
    extra.write_text("train: {batch_size: 7}\nmodel: {backbone: {depth: 34}}\n")
    cfg = load_run_config([CONFIGS / "det_lite.yaml", extra], ["train.batch_size=3"])
    assert cfg.train.batch_size == 3 and cfg.model.backbone.depth == 34
    assert cfg.model.backbone.fpn_channels == 96  # untouched keys keep the earlier file's value
