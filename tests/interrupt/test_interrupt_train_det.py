"""``transgrasp train det`` killed mid-run (SIGTERM, then SIGKILL of the ``--resume``) loses nothing.

Checkpoints appear whole and the rerun continues from the latest one: the final weights, every kept
checkpoint and ``metrics.jsonl`` (its ``elapsed_s`` aside) equal an uninterrupted run's, and the rows of
the steps before the resumed checkpoint are the killed run's own (those steps were not run again).
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
import yaml
from interrupt_kit import assert_clean_sigterm, assert_complete, signal_when, write_toy_dataset
from train_kit import assert_same_run, latest_step, logged_past_checkpoint, steps_logged

from transgrasp.cli import main
from transgrasp.core.config import to_dict
from transgrasp.perception.config import BackboneConfig, DetModelConfig, EdgeConfig
from transgrasp.training import TrainConfig
from transgrasp.training.det import DetRunConfig

MAX_STEPS = 8


def _tiny_run_config() -> DetRunConfig:
    """A ResNet-18 detector shrunk to well under a second per step on one core; evaluated every epoch (2 steps)."""
    model = DetModelConfig(
        min_size=64, max_size=64, backbone=BackboneConfig(depth=18, fpn_channels=32, norm="gn"),
        anchor_sizes=(8, 16, 32, 64, 128), rpn_pre_nms_top_n_train=200, rpn_post_nms_top_n_train=50,
        rpn_pre_nms_top_n_test=100, rpn_post_nms_top_n_test=20, rpn_batch_size_per_image=64,
        box_batch_size_per_image=32, box_representation_size=64, box_detections_per_img=10, mask_layers=(32,),
        edge=EdgeConfig(channels=8, num_convs=1),
    )
    model.attention.reduction = 4
    cfg = DetRunConfig(model=model)
    cfg.data.val_fraction = 0.3
    cfg.train = TrainConfig(max_steps=MAX_STEPS, batch_size=2, device="cpu", checkpoint_every_steps=2,
                            keep_checkpoints=1, log_every_steps=3)
    return cfg


@pytest.fixture(scope="module")
def setup(tmp_path_factory) -> tuple[Path, Path, Path]:
    """(dataset, config file, reference run folder)."""
    root = tmp_path_factory.mktemp("det")
    write_toy_dataset(root / "data", 6, size=(64, 64))
    config = root / "tiny.yaml"
    config.write_text(yaml.safe_dump(to_dict(_tiny_run_config())))
    ref = root / "ref"
    assert main(["train", "det", "--config", str(config), "--data", str(root / "data"), "--out", str(ref),
                 "--no-progress"]) == 0
    return root / "data", config, ref


def test_train_det_killed_twice_resumes_to_the_uninterrupted_run(setup, tmp_path) -> None:
    data, config, ref = setup
    run = tmp_path / "run"
    first_argv = ["train", "det", "--config", str(config), "--data", str(data), "--out", str(run), "--no-progress"]
    resume_argv = ["train", "det", "--data", str(data), "--out", str(run), "--resume", "--no-progress"]

    code, err = signal_when(first_argv, lambda: logged_past_checkpoint(run), signal.SIGTERM, tmp_path / "logs")
    assert_clean_sigterm(code, err, "train det")
    assert "--resume" in err.strip().splitlines()[-1]
    assert assert_complete(run) == []  # SIGTERM unwinds: no staging left
    first = latest_step(run)
    assert 2 <= first < MAX_STEPS and not (run / "model.safetensors").exists()
    assert max(s for s, _ in steps_logged(run)) > first  # rows the resumed run must drop and log again

    code, _ = signal_when(resume_argv, lambda: latest_step(run) > first, signal.SIGKILL, tmp_path / "logs")
    assert code == -signal.SIGKILL
    # SIGKILL may leave hidden staging (``checkpoints/.step_*``, ``.metrics.jsonl.*``), never a partial file
    assert all(p.name.startswith((".step_", ".metrics.jsonl.")) for p in assert_complete(run))
    second = latest_step(run)
    assert first < second < MAX_STEPS
    killed_rows = steps_logged(run)

    assert main(resume_argv) == 0
    assert not list(run.rglob(".*"))  # the rerun cleared what the kill left
    assert_same_run(run, ref, kept_rows=[r for r in killed_rows if r[0] <= second])
