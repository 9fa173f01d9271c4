"""`transgrasp train depth` and `transgrasp eval depth` end to end on a tiny written synthetic dataset."""

from __future__ import annotations

import json

import numpy as np
import yaml
from depth_toys import TINY, toy_scene

from transgrasp.cli import main
from transgrasp.core.config import to_dict
from transgrasp.datasets.synthetic import write_sample
from transgrasp.evaluation.depth import METRIC_KEYS


def _write_dataset(root, n: int = 4) -> None:
    for i in range(n):
        s = toy_scene(10 + i)
        ids = np.zeros(s["depth_gt_m"].shape, np.uint16)
        ids[s["masks"][0]] = 1
        K = s["intrinsics"]
        write_sample(
            root, f"{i:06d}", rgb=s["rgb"], depth_raw_m=s["depth_raw_m"], depth_gt_m=s["depth_gt_m"],
            normals_gt=np.full((*ids.shape, 3), np.nan, np.float32), instance_ids=ids,
            meta={"intrinsics": K.to_dict(), "objects": [{"id": 1, "type": "beaker", "transparent": True}]},
        )


def test_train_then_eval_depth_cli(tmp_path, capsys):
    data = tmp_path / "data"
    _write_dataset(data)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({
        "model": to_dict(TINY),
        "data": {"val_fraction": 0.25, "edge_dropout": 0.0},
        "train": {"max_steps": 6, "batch_size": 2, "device": "cpu", "checkpoint_every_steps": 3,
                  "optim": {"name": "adamw", "lr": 0.003}, "schedule": {"name": "constant", "warmup_steps": 0}},
    }))
    run = tmp_path / "run"
    args = ["train", "depth", "--config", str(config), "--data", str(data), "--out", str(run), "--no-progress"]
    assert main(args) == 0
    assert (run / "model.safetensors").is_file() and (run / "config.yaml").is_file()
    assert "finished: 6/6 steps" in capsys.readouterr().out

    out = tmp_path / "eval.json"
    code = main(["eval", "depth", "--data", str(data), "--weights", str(run), "--baseline-weights", str(run),
                 "--out", str(out)])
    assert code == 0
    results = json.loads(out.read_text())
    assert list(results) == ["raw", "classical (ipbasic)", "one-view models (+classical)", "TDCNet baseline",
                             "ours (EGAG + MGR)"]
    for entry in results.values():
        assert set(METRIC_KEYS) <= set(entry) and entry["n_images"] == 4
    printed = capsys.readouterr().out
    assert "RMSE" in printed and "classical (ipbasic)" in printed
    # raw depth on glass is holes and see-through returns: the classical fill must beat it here
    assert results["classical (ipbasic)"]["mae"] < results["raw"]["mae"]


def test_eval_depth_cli_bad_data_is_a_clear_error(tmp_path, capsys):
    code = main(["eval", "depth", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.json")])
    assert code == 2
    assert "error" in capsys.readouterr().err


def test_eval_depth_per_object_rows(tmp_path, capsys):
    import csv

    data = tmp_path / "data"
    _write_dataset(data, n=2)
    out, rows_csv = tmp_path / "eval.json", tmp_path / "objects.csv"
    assert main(["eval", "depth", "--data", str(data), "--out", str(out), "--per-object", str(rows_csv)]) == 0
    results = json.loads(out.read_text())
    rows = list(csv.DictReader(rows_csv.open()))
    methods = {r["method"] for r in rows}
    assert methods == set(results)  # one object per image, every method
    assert len(rows) == 2 * len(methods)
    # the rows pool to the table's RMSE here: one object per image, and the mask is the whole region
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        per_image = [float(r["rmse_m"]) for r in mine if r["rmse_m"]]
        if m == "raw" or not per_image:
            continue  # (raw leaves holes the table counts differently)
        assert abs(np.mean(per_image) - results[m]["rmse"]) < 0.02 * results[m]["rmse"] + 1e-4
    printed = capsys.readouterr().out
    assert "share %" in printed and "bias mm" in printed  # the worst-objects table
