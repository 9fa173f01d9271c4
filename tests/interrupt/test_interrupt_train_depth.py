"""``transgrasp train depth`` killed mid-run (SIGTERM, then SIGKILL of the ``--resume``) loses nothing.

As for the detector: whole checkpoints, a rerun with ``--resume`` that continues from the latest one, and a
final run folder equal to an uninterrupted run's (``metrics.jsonl``'s ``elapsed_s`` aside).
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
from transgrasp.depth.config import DepthModelConfig

MAX_STEPS = 8

#: A network small enough for one-thread runs at 64x48 (the depth tests' TINY).
TINY = DepthModelConfig(
    input_width=64, input_height=48, channels=(8, 16, 32, 64), depth_blocks=(1, 1, 1, 1), rgb_blocks=(1, 1, 1, 1),
    rgb_heads=(1, 1, 2, 2), window_size=3, decoder_channels=(16, 8, 8), decoder_convs=1, head_channels=8,
)


@pytest.fixture(scope="module")
def setup(tmp_path_factory) -> tuple[Path, Path, Path]:
    """(dataset, config file, reference run folder); evaluated every epoch (3 steps), checkpoints every 2."""
    root = tmp_path_factory.mktemp("depth")
    write_toy_dataset(root / "data", 6)
    config = root / "tiny.yaml"
    config.write_text(yaml.safe_dump({
        "model": to_dict(TINY),
        "data": {"val_fraction": 0.2, "edge_dropout": 0.2},
        "train": {"max_steps": MAX_STEPS, "batch_size": 2, "device": "cpu", "checkpoint_every_steps": 2,
                  "keep_checkpoints": 2, "log_every_steps": 3,
                  "optim": {"name": "adamw", "lr": 0.003}, "schedule": {"name": "constant", "warmup_steps": 0}},
    }))
    ref = root / "ref"
    assert main(["train", "depth", "--config", str(config), "--data", str(root / "data"), "--out", str(ref),
                 "--no-progress"]) == 0
    return root / "data", config, ref


def test_train_depth_killed_twice_resumes_to_the_uninterrupted_run(setup, tmp_path) -> None:
    data, config, ref = setup
    run = tmp_path / "run"
    argv = ["train", "depth", "--config", str(config), "--data", str(data), "--out", str(run), "--no-progress"]

    code, err = signal_when(argv, lambda: logged_past_checkpoint(run), signal.SIGTERM, tmp_path / "logs")
    assert_clean_sigterm(code, err, "train depth")
    assert "--resume" in err.strip().splitlines()[-1]
    assert assert_complete(run) == []  # SIGTERM unwinds: no staging left
    first = latest_step(run)
    assert 2 <= first < MAX_STEPS and not (run / "model.safetensors").exists()
    assert max(s for s, _ in steps_logged(run)) > first  # rows the resumed run must drop and log again

    code, _ = signal_when([*argv, "--resume"], lambda: latest_step(run) > first, signal.SIGKILL, tmp_path / "logs")
    assert code == -signal.SIGKILL
    # SIGKILL may leave hidden staging (``checkpoints/.step_*``, ``.metrics.jsonl.*``), never a partial file
    assert all(p.name.startswith((".step_", ".metrics.jsonl.")) for p in assert_complete(run))
    second = latest_step(run)
    assert first < second < MAX_STEPS
    killed_rows = steps_logged(run)

    assert main([*argv, "--resume"]) == 0
    assert not list(run.rglob(".*"))  # the rerun cleared what the kill left
    assert_same_run(run, ref, kept_rows=[r for r in killed_rows if r[0] <= second])
