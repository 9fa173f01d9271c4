"""The shared training loop on a toy regression task: convergence, resume, schedule, checkpoints."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from torch import nn

from transgrasp.checkpoint import latest_checkpoint, load_state
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.training import Task, TrainConfig, epoch_batches, fit, load_weights, lr_factor, read_weights
from transgrasp.training.config import OptimConfig, ScheduleConfig

torch.set_num_threads(1)

W_TRUE = np.array([1.5, -2.0, 0.5], dtype=np.float32)


class ToyTask(Task):
    """y = x · w_true + 0.3, with a noise augmentation drawn from the loop's per-sample rng."""

    name = "toy"

    def __init__(self, n: int = 24, width: int = 3):
        rng = np.random.default_rng(0)
        self.x = rng.normal(size=(n, 3)).astype(np.float32)
        self.y = self.x @ W_TRUE + 0.3
        self.width = width
        self.augment_calls = 0

    def build_model(self) -> nn.Module:
        return nn.Sequential(nn.Linear(3, self.width), nn.Linear(self.width, 1))

    def train_dataset(self):
        return [(self.x[i], self.y[i]) for i in range(len(self.x))]

    def val_dataset(self):
        return self.train_dataset()[:8]

    def augment(self, sample, rng):
        self.augment_calls += 1
        x, y = sample
        return x + rng.normal(scale=0.01, size=3).astype(np.float32), y

    def collate(self, samples):
        x = torch.from_numpy(np.stack([s[0] for s in samples]))
        y = torch.tensor([s[1] for s in samples], dtype=torch.float32)
        return x, y

    def loss(self, model, batch):
        x, y = batch
        err = model(x)[:, 0] - y
        mse = (err**2).mean()
        return mse, {"mse": mse}

    def evaluate(self, model, dataset, device):
        x, y = self.collate(list(dataset))
        return {"val_mse": float(((model(x)[:, 0] - y) ** 2).mean())}


def _cfg(**kw) -> TrainConfig:
    base = dict(
        epochs=4,
        batch_size=4,
        seed=3,
        checkpoint_every_steps=5,
        log_every_steps=2,
        optim=OptimConfig(name="sgd", lr=0.05, momentum=0.9),
        schedule=ScheduleConfig(name="cosine", warmup_steps=3),
        device="cpu",
    )
    base.update(kw)
    return TrainConfig(**base)


def test_fit_lowers_loss_and_writes_run_layout(tmp_path):
    res = fit(ToyTask(), _cfg(), tmp_path / "run", progress=False)
    assert res.step == res.total_steps == 4 * 6
    assert np.mean(res.losses[-4:]) < 0.2 * np.mean(res.losses[:4])
    assert (tmp_path / "run" / "model.safetensors").is_file()
    assert (tmp_path / "run" / "config.yaml").is_file()
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    evals = [r["eval"] for r in rows if "eval" in r]
    assert [e["step"] for e in evals] == [6, 12, 18, 24]  # once per epoch
    assert evals[-1]["val_mse"] < evals[0]["val_mse"]
    assert {"step", "lr", "loss", "mse"} <= set(next(r for r in rows if "loss" in r))
    # keep_checkpoints=3 prunes older step folders; the state file reloads with weights_only
    kept = sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    assert kept == ["step_00000015", "step_00000020", "step_00000024"]
    state = load_state(latest_checkpoint(tmp_path / "run") / "trainer_state.pt")
    assert state["step"] == 24


def test_resume_reproduces_uninterrupted_run(tmp_path):
    full = fit(ToyTask(), _cfg(), tmp_path / "a", progress=False)
    part = fit(ToyTask(), _cfg(), tmp_path / "b", progress=False, stop_after_steps=9)
    assert part.stopped_early and part.step == 9 and part.weights is None
    with pytest.raises(InputError, match="resume"):
        fit(ToyTask(), _cfg(), tmp_path / "b", progress=False)
    rest = fit(ToyTask(), _cfg(), tmp_path / "b", progress=False, resume=True)
    assert rest.step == 24 and len(rest.losses) == 24 - 9
    assert rest.losses == pytest.approx(full.losses[9:], rel=1e-6, abs=1e-9)
    wa = read_weights(tmp_path / "a" / "model.safetensors")
    wb = read_weights(tmp_path / "b" / "model.safetensors")
    for k in wa:
        torch.testing.assert_close(wa[k], wb[k], rtol=1e-6, atol=1e-7)


def test_init_weights_starts_from_previous_run(tmp_path):
    first = fit(ToyTask(), _cfg(epochs=3), tmp_path / "pre", progress=False)
    fine = fit(ToyTask(), _cfg(epochs=1, optim=OptimConfig(lr=0.005)), tmp_path / "ft", progress=False,
               init_weights=tmp_path / "pre")
    # the fine-tuning run starts where pre-training ended, not from a fresh init
    assert fine.losses[0] < 0.5 * first.losses[0]


def test_wrong_architecture_names_mismatched_keys(tmp_path):
    fit(ToyTask(width=3), _cfg(epochs=1), tmp_path / "run", progress=False)
    model = ToyTask(width=5).build_model()
    with pytest.raises(CheckpointError) as err:
        load_weights(model, tmp_path / "run" / "model.safetensors")
    msg = str(err.value)
    assert "0.weight (3, 3) vs model (5, 3)" in msg and "1.weight" in msg and "shape mismatch" in msg
    with pytest.raises(CheckpointError, match=r"missing from the file: 2\.bias, 2\.weight"):
        load_weights(nn.Sequential(nn.Linear(3, 3), nn.Linear(3, 1), nn.Linear(1, 1)), tmp_path / "run")


def test_torch_file_is_read_weights_only(tmp_path):
    model = ToyTask().build_model()
    torch.save({"state_dict": model.state_dict()}, tmp_path / "w.pth")
    other = ToyTask().build_model()
    load_weights(other, tmp_path / "w.pth")
    torch.testing.assert_close(other[0].weight, model[0].weight)
    torch.save({"weights": model.state_dict(), "fn": ToyTask}, tmp_path / "pickled.pth")
    with pytest.raises(CheckpointError, match="weights_only=True"):
        read_weights(tmp_path / "pickled.pth")


def test_lr_schedule_values():
    cos = ScheduleConfig(name="cosine", warmup_steps=10, warmup_factor=0.1, min_lr_factor=0.0)
    assert lr_factor(0, 110, cos) == pytest.approx(0.1)
    assert lr_factor(5, 110, cos) == pytest.approx(0.55)
    assert lr_factor(10, 110, cos) == pytest.approx(1.0)
    assert lr_factor(60, 110, cos) == pytest.approx(0.5)
    assert lr_factor(110, 110, cos) == pytest.approx(0.0, abs=1e-12)
    step = ScheduleConfig(name="step", warmup_steps=0, milestones=(0.5, 0.75), gamma=0.1)
    assert [lr_factor(s, 100, step) for s in (0, 49, 50, 74, 75, 99)] == pytest.approx([1, 1, 0.1, 0.1, 0.01, 0.01])


def test_epoch_batches_shard_and_cover():
    b0 = epoch_batches(10, 2, seed=1, epoch=0, rank=0, world_size=2)
    b1 = epoch_batches(10, 2, seed=1, epoch=0, rank=1, world_size=2)
    flat = sorted(i for b in b0 + b1 for i in b)
    assert flat == list(range(10)) and len(b0) == len(b1) == math.ceil(5 / 2)
    assert epoch_batches(10, 2, 1, 0) == epoch_batches(10, 2, 1, 0)
    assert epoch_batches(10, 2, 1, 0) != epoch_batches(10, 2, 1, 1)
    # 7 samples over 2 ranks: padded so both ranks take the same number of steps
    assert [len(b) for b in epoch_batches(7, 4, 0, 0, 0, 2)] == [4] == [len(b) for b in epoch_batches(7, 4, 0, 0, 1, 2)]


def test_empty_dataset_is_a_clear_error(tmp_path):
    class Empty(ToyTask):
        def train_dataset(self):
            return []

    with pytest.raises(InputError, match="training set is empty"):
        fit(Empty(), _cfg(), tmp_path / "run", progress=False)


def test_time_budget_stops_with_a_checkpoint_and_resume_finishes(tmp_path):
    res = fit(ToyTask(), _cfg(max_minutes=1e-9), tmp_path / "run", progress=False)
    assert res.stopped_early and res.step == 1 and res.weights is None
    assert latest_checkpoint(tmp_path / "run").name == "step_00000001"
    done = fit(ToyTask(), _cfg(), tmp_path / "run", progress=False, resume=True)
    assert done.step == 24 and not done.stopped_early and done.weights is not None
