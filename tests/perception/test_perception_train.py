"""The detector through the shared loop: a short run lowers the loss; the train/eval CLI end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from det_toys import ellipse_sample, tiny_config

from transgrasp.cli import main
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.training import TrainConfig, fit
from transgrasp.training.config import OptimConfig, ScheduleConfig
from transgrasp.training.det import DetRunConfig, DetTask


def test_short_training_run_lowers_the_loss(tmp_path):
    data = [ellipse_sample(i) for i in range(6)]
    cfg = DetRunConfig(
        model=tiny_config(),
        train=TrainConfig(
            max_steps=14, batch_size=2, seed=0, device="cpu", checkpoint_every_steps=100,
            optim=OptimConfig(name="sgd", lr=0.02), schedule=ScheduleConfig(name="constant", warmup_steps=3),
        ),
    )
    res = fit(DetTask(cfg, data), cfg.train, tmp_path / "run", progress=False)
    assert res.step == 14 and all(np.isfinite(res.losses))
    assert np.mean(res.losses[-4:]) < 0.85 * np.mean(res.losses[:4])
    rows = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert {"loss_edge", "loss_mask", "loss_classifier", "loss_objectness"} <= set(rows[0])


def _write_synth(root, n):
    from transgrasp.datasets.synthetic import write_sample

    for i in range(n):
        s = ellipse_sample(100 + i, size=64, opaque_distractor=True)
        ids = np.zeros((64, 64), np.uint16)
        for k, m in enumerate(s.masks):
            ids[m] = k + 1
        objects = [{"id": k + 1, "type": "beaker" if t else "box", "transparent": bool(t)}
                   for k, t in enumerate(s.transparent)]
        write_sample(
            root, f"{i:06d}", rgb=s.rgb, depth_raw_m=np.full((64, 64), 0.6, np.float32),
            depth_gt_m=np.full((64, 64), 0.6, np.float32), normals_gt=np.full((64, 64, 3), np.nan, np.float32),
            instance_ids=ids,
            meta={"intrinsics": CameraIntrinsics(60.0, 60.0, 31.5, 31.5, 64, 64).to_dict(), "objects": objects},
        )


def test_train_and_eval_cli_end_to_end(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich wraps the table to the terminal width
    _write_synth(tmp_path / "data", 4)
    cfg_file = tmp_path / "tiny.yaml"
    import yaml

    from transgrasp.core.config import to_dict

    cfg = DetRunConfig(model=tiny_config())
    cfg.train = TrainConfig(max_steps=3, batch_size=2, checkpoint_every_steps=2, device="cpu")
    cfg.data.val_fraction = 0.0
    cfg_file.write_text(yaml.safe_dump(to_dict(cfg)))
    variant = tmp_path / "baseline.yaml"
    variant.write_text("model:\n  attention: {enabled: false}\n  edge: {enabled: false}\n")
    run = tmp_path / "run"
    argv = ["train", "det", "--config", str(cfg_file), "--data", str(tmp_path / "data"), "--out", str(run),
            "--no-progress", "--set", "train.max_steps=2"]
    assert main(argv) == 0
    assert "2/2 steps" in capsys.readouterr().out
    # extend the finished run by one step through --resume (saved config, overridden step budget)
    assert main(["train", "det", "--data", str(tmp_path / "data"), "--out", str(run), "--resume", "--no-progress",
                 "--set", "train.max_steps=3"]) == 0
    assert "3/3 steps" in capsys.readouterr().out
    assert main(["train", "det", "--config", str(cfg_file), "--config", str(variant), "--data", str(tmp_path / "data"),
                 "--out", str(tmp_path / "run_base"), "--no-progress"]) == 0
    out = tmp_path / "table.json"
    assert main(["eval", "det", "--weights", str(run), str(tmp_path / "run_base"), "--data", str(tmp_path / "data"),
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Boundary F" in printed and "Baseline (Mask R-CNN)" in printed and "Ours (full method)" in printed
    table = json.loads(out.read_text())
    assert set(table) == {"full", "baseline"}
    for row in table.values():
        assert set(row) == {"ap_box", "ap_mask", "boundary_iou_ap", "boundary_f"}
        assert all(0.0 <= v <= 100.0 for v in row.values())


def test_cli_errors_are_clear(tmp_path, capsys):
    _write_synth(tmp_path / "data", 1)
    assert main(["train", "det", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "r")]) == 2
    assert "give --config" in capsys.readouterr().err
    assert main(["eval", "det", "--weights", str(tmp_path / "nothing"), "--data", str(tmp_path / "data"),
                 "--out", str(tmp_path / "x.json")]) == 2
    assert "weights not found" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["model.backbone.depth=19", "model.nope=1"])
def test_bad_config_values_are_rejected(bad):
    from transgrasp.core.errors import InputError
    from transgrasp.training.det import load_run_config

    with pytest.raises(InputError):
        load_run_config([], [bad])


def test_detector_resume_reproduces_the_uninterrupted_run(tmp_path):
    """RPN/RoI sampling draws from torch's RNG: the checkpoint's RNG state makes the resumed steps identical."""
    data = [ellipse_sample(i) for i in range(4)]
    cfg = DetRunConfig(model=tiny_config(), train=TrainConfig(max_steps=4, batch_size=2, device="cpu",
                                                              checkpoint_every_steps=2))
    full = fit(DetTask(cfg, data), cfg.train, tmp_path / "a", progress=False)
    fit(DetTask(cfg, data), cfg.train, tmp_path / "b", progress=False, stop_after_steps=2)
    rest = fit(DetTask(cfg, data), cfg.train, tmp_path / "b", progress=False, resume=True)
    assert rest.losses == pytest.approx(full.losses[2:], rel=1e-5)
