"""A short run of the shared training loop on tiny synthetic scenes lowers the depth loss."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from depth_toys import TINY, toy_sample

from transgrasp.core.errors import InputError
from transgrasp.depth import Completer
from transgrasp.training import OptimConfig, ScheduleConfig, TrainConfig, fit
from transgrasp.training.depth import DepthDataConfig, DepthRunConfig, DepthTask, augment_prepared, prepare_sample


def _run_cfg(steps: int) -> DepthRunConfig:
    train = TrainConfig(
        max_steps=steps,
        batch_size=4,
        device="cpu",
        checkpoint_every_steps=0,
        log_every_steps=5,
        eval_every_steps=20,
        optim=OptimConfig(name="adamw", lr=3e-3, weight_decay=0.0),
        schedule=ScheduleConfig(name="constant", warmup_steps=0),
    )
    return DepthRunConfig(model=TINY, data=DepthDataConfig(edge_dropout=0.0), train=train)


def test_short_training_lowers_the_loss_and_the_run_loads_as_a_completer(tmp_path):
    samples = [toy_sample(i) for i in range(4)]
    cfg = _run_cfg(40)
    task = DepthTask(cfg, samples, samples[:2])
    result = fit(task, cfg.train, tmp_path / "run", run_config=task.run_config(), progress=False)
    first, last = np.mean(result.losses[:4]), np.mean(result.losses[-4:])
    assert last < 0.5 * first, (first, last)
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    train_rows = [r for r in rows if "l1" in r]
    assert train_rows and {"l1", "normal", "mgr"} <= set(train_rows[0])
    assert any("val_rmse" in r.get("eval", {}) for r in rows)  # evaluation through depth_metrics ran
    completer = Completer.from_pretrained(tmp_path / "run")
    s = samples[0]
    out = completer(s.rgb, s.depth_raw_m, np.zeros(s.rgb.shape[:2], np.float32), s.masks)
    glass = s.transparent_mask
    err_net = np.abs(out[glass] - s.depth_gt_m[glass]).mean()
    err_raw = np.abs(s.depth_raw_m[glass] - s.depth_gt_m[glass]).mean()
    assert err_net < err_raw  # after 40 steps it already beats holes + see-through depth on the glass


def test_prepared_sample_shapes_and_flip_mirrors_the_principal_point():
    s = toy_sample(7)
    item = prepare_sample(s, TINY)
    assert item["rgb"].shape == (3, 48, 64) and item["depth_gt_m"].shape == (1, 48, 64)
    assert item["edge"].max() == 1.0 and item["obj_mask"].sum() == s.transparent_mask.sum()
    cfg = DepthDataConfig(hflip=True, color_jitter=0.0, edge_dropout=0.0)
    item["K"][0, 2] = 20.0  # off-centre principal point, so the mirror is visible
    flip_seed = next(seed for seed in range(100) if np.random.default_rng(seed).random() < 0.5)
    out = augment_prepared(item, np.random.default_rng(flip_seed), cfg)
    assert out["K"][0, 2] == pytest.approx(63 - 20.0)
    np.testing.assert_array_equal(out["obj_mask"], item["obj_mask"][..., ::-1])
    np.testing.assert_array_equal(out["rgb"], item["rgb"][..., ::-1])
    keep_seed = next(seed for seed in range(100) if np.random.default_rng(seed).random() >= 0.5)
    same = augment_prepared(item, np.random.default_rng(keep_seed), cfg)
    np.testing.assert_array_equal(same["obj_mask"], item["obj_mask"])


def test_sample_without_ground_truth_is_rejected():
    s = toy_sample(8)
    from dataclasses import replace

    with pytest.raises(InputError, match="no depth_gt_m"):
        prepare_sample(replace(s, depth_gt_m=None), TINY)


def test_freeze_preset_reaches_the_optimizer_without_frozen_parameters():
    cfg = _run_cfg(1)
    cfg.freeze_stages = 3
    model = DepthTask(cfg, [toy_sample(0)]).build_model()
    n_frozen = sum(p.numel() for p in model.parameters() if not p.requires_grad)
    assert n_frozen > 0 and model.frozen_stages == 3
    assert all(p.requires_grad for p in model.decoder.parameters())
    assert isinstance(model, torch.nn.Module)
