"""Weight calibration: recovers a known scoring rule; label files; the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from transgrasp.cli import main
from transgrasp.core.errors import InputError
from transgrasp.grasp.calibration import Labels, calibrate, fit_weights, read_labels, top1_accuracy, write_labels
from transgrasp.grasp.refine import COMPONENTS


def _synthetic_labels(n_groups: int = 40, per: int = 5, seed: int = 0) -> tuple[Labels, np.ndarray]:
    rng = np.random.default_rng(seed)
    true_w = np.array([0.0, 0.3, 1.0, 0.6, 0.2, 0.4])
    X = rng.uniform(size=(n_groups * per, 6))
    y = (X @ true_w > np.median(X @ true_w)).astype(float)
    groups = np.repeat([f"scene{i}:obj1" for i in range(n_groups)], per)
    return Labels(X, y, groups), true_w


def test_linear_fit_recovers_exact_linear_rule() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(size=(50, 6))
    w = np.array([0.1, 0.2, 0.3, 0.0, 0.5, 0.25])
    got, b = fit_weights(X, X @ w + 0.05, "linear")
    np.testing.assert_allclose(got, w, atol=1e-10)
    assert b == pytest.approx(0.05)


@pytest.mark.parametrize("method", ["linear", "nnls", "logistic"])
def test_calibration_ranks_held_out_grasps(method: str) -> None:
    labels, true_w = _synthetic_labels()
    out = calibrate(labels, method=method, heldout_fraction=0.3, seed=0)
    assert set(out["weights"]) == set(COMPONENTS)
    assert out["heldout"]["top1"] >= 0.9
    assert out["heldout"]["correlation"] > 0.6
    assert out["heldout_raw_only"]["correlation"] < 0.3  # raw carries no signal in this rule
    w = np.array([out["weights"][c] for c in COMPONENTS])
    assert np.argmax(w) == np.argmax(true_w)
    if method == "nnls":
        assert np.all(w >= 0)


def test_top1_accuracy_by_hand() -> None:
    scores = np.array([0.9, 0.1, 0.5, 0.6])
    y = np.array([1.0, 0.0, 0.0, 1.0])
    acc, n = top1_accuracy(scores, y, np.array(["a", "a", "b", "b"]))
    assert n == 2 and acc == 1.0
    acc, _ = top1_accuracy(-scores, y, np.array(["a", "a", "b", "b"]))
    assert acc == 0.0


def test_label_files_and_cli(tmp_path: Path) -> None:
    labels, _ = _synthetic_labels(n_groups=20)
    rows = [{"group": g, "candidate": i % 5, **{c: float(x[j]) for j, c in enumerate(COMPONENTS)}, "success": bool(s)}
            for i, (g, x, s) in enumerate(zip(labels.groups, labels.X, labels.y, strict=True))]
    rows[0]["q"] = None  # Q1 not computed -> 0
    path = tmp_path / "labels.csv"
    write_labels(path, rows)
    back = read_labels(path)
    assert len(back) == len(rows) and back.X[0, -1] == 0.0
    np.testing.assert_allclose(back.X[1:], labels.X[1:])
    jpath = tmp_path / "labels.json"
    jpath.write_text(json.dumps({"rows": rows}))
    np.testing.assert_allclose(read_labels(jpath).y, labels.y)
    out = tmp_path / "weights.json"
    assert main(["calibrate", "--labels", str(path), "--out", str(out), "--method", "nnls"]) == 0
    data = json.loads(out.read_text())
    assert set(data["weights"]) == set(COMPONENTS) and data["n_rows"] == len(rows)
    from transgrasp.grasp import ScoreWeights

    assert ScoreWeights.from_json(out).angle == pytest.approx(data["weights"]["angle"])


def test_bad_label_files(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("group,raw,success\na,0.1,1\n")
    with pytest.raises(InputError, match="lacks column"):
        read_labels(p)
    labels, _ = _synthetic_labels(n_groups=4)
    with pytest.raises(InputError, match="both outcomes"):
        calibrate(Labels(labels.X, np.ones(len(labels)), labels.groups))
    with pytest.raises(InputError, match="not found"):
        read_labels(tmp_path / "missing.csv")
    assert main(["calibrate", "--labels", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "w.json")]) == 2
