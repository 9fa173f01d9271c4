"""Fit the score weights to labelled grasp outcomes (paper: 200 labelled grasps, linear regression).

Labels file
-----------
CSV with header ``group,candidate,raw,radial,angle,centroid,anti,q,success`` or JSON
``{"rows": [{"group", "candidate", "raw", ..., "q", "success"}]}``. ``group`` names one object
in one scene (the unit within which grasps compete for top-1), ``success`` is 0/1 (or
true/false). A missing/empty component counts as 0 (e.g. Q1 not computed).

Methods
-------
``linear`` (least squares, the paper), ``nnls`` (non-negative least squares: weights stay
interpretable as importances), ``logistic`` (L2-regularised, Newton/IRLS in numpy — no
scikit-learn dependency). An intercept is fitted and reported but does not change rankings.
Reported: Pearson correlation of the fitted score with success, and held-out top-1
accuracy (groups split by a seeded shuffle; in each held-out group the best-scored grasp is
picked and counted as a hit if it succeeded), next to the default weights and raw-only.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.optimize import nnls

from transgrasp.core.errors import InputError
from transgrasp.core.io import atomic_path
from transgrasp.grasp.refine import COMPONENTS, ScoreWeights

__all__ = ["Labels", "calibrate", "fit_weights", "read_labels", "top1_accuracy", "write_labels"]

_HEADER = ("group", "candidate", *COMPONENTS, "success")


@dataclass(frozen=True)
class Labels:
    """Labelled candidates: ``X`` (M, 6) components in ``COMPONENTS`` order, ``y`` (M,) 0/1, ``groups`` (M,) str."""

    X: np.ndarray
    y: np.ndarray
    groups: np.ndarray

    def __len__(self) -> int:
        return int(self.y.shape[0])


def _num(value: Any, where: str) -> float:
    if value is None or (isinstance(value, str) and value.strip() == ""):
        return 0.0
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: {value!r} is not a number") from exc
    if not np.isfinite(out):
        return 0.0
    return out


def _success(value: Any, where: str) -> float:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return float(value.strip().lower() == "true")
    v = _num(value, where)
    if v not in (0.0, 1.0):
        raise InputError(f"{where}: success must be 0/1 or true/false, got {value!r}")
    return v


def read_labels(path: str | Path) -> Labels:
    """Read a labels CSV or JSON (format in the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"labels file not found: {path}")
    rows: Any
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: invalid JSON ({exc})") from exc
        rows = data.get("rows") if isinstance(data, dict) else data
        if not isinstance(rows, list):
            raise InputError(f"{path}: expected {{'rows': [...]}} or a list of rows")
    else:
        try:
            with path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                missing = [c for c in ("group", *COMPONENTS[:-1], "success") if c not in (reader.fieldnames or [])]
                if missing:
                    raise InputError(f"{path}: CSV lacks column(s) {missing}; header must be {','.join(_HEADER)}")
                rows = list(reader)
        except (UnicodeDecodeError, csv.Error) as exc:
            header = ",".join(_HEADER)
            raise InputError(f"{path}: not a readable CSV text file ({exc}); header must be {header}") from exc
    if not rows:
        raise InputError(f"{path}: no labelled grasps")
    X = np.zeros((len(rows), len(COMPONENTS)))
    y = np.zeros(len(rows))
    groups = []
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or "success" not in row:
            raise InputError(f"{path}: row {i} needs a 'success' field")
        for j, c in enumerate(COMPONENTS):
            X[i, j] = _num(row.get(c), f"{path} row {i} {c}")
        y[i] = _success(row["success"], f"{path} row {i}")
        groups.append(str(row.get("group", i)))
    return Labels(X, y, np.array(groups))


def write_labels(path: str | Path, rows: list[dict[str, Any]]) -> None:
    """Write rows (dicts with group, candidate, the components and success) as a labels CSV, atomically."""
    with atomic_path(path, suffix=".csv") as tmp, tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(_HEADER), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            out = {k: row.get(k, "") for k in _HEADER}
            for c in COMPONENTS:
                v = out[c]
                out[c] = "" if v is None or (isinstance(v, float) and not np.isfinite(v)) else v
            out["success"] = int(bool(row.get("success")))
            writer.writerow(out)


def _logistic(X: np.ndarray, y: np.ndarray, l2: float = 1e-2, iters: int = 50) -> np.ndarray:
    """L2-regularised logistic regression by Newton's method (IRLS); X has an intercept column last."""
    beta = np.zeros(X.shape[1])
    reg = l2 * np.eye(X.shape[1])
    reg[-1, -1] = 0.0  # do not shrink the intercept
    for _ in range(iters):
        p = 1.0 / (1.0 + np.exp(-np.clip(X @ beta, -30, 30)))
        grad = X.T @ (p - y) + reg @ beta
        H = (X * (p * (1 - p))[:, None]).T @ X + reg + 1e-9 * np.eye(X.shape[1])
        step = np.linalg.solve(H, grad)
        beta -= step
        if np.abs(step).max() < 1e-8:
            break
    return beta


def fit_weights(
    X: np.ndarray, y: np.ndarray, method: Literal["linear", "nnls", "logistic"] = "linear"
) -> tuple[np.ndarray, float]:
    """``(weights (6,), intercept)`` fitted to success ``y`` on components ``X``."""
    A = np.column_stack([X, np.ones(len(X))])
    if method == "linear":
        beta, *_ = np.linalg.lstsq(A, y, rcond=None)
    elif method == "nnls":
        # intercept free: centre both sides, fit non-negative weights, recover the intercept
        xm, ym = X.mean(axis=0), y.mean()
        w, _ = nnls(X - xm, y - ym)
        beta = np.append(w, ym - xm @ w)
    elif method == "logistic":
        beta = _logistic(A, y)
    else:
        raise InputError(f"unknown calibration method {method!r}; use linear, nnls or logistic")
    return beta[:-1], float(beta[-1])


def top1_accuracy(scores: np.ndarray, y: np.ndarray, groups: np.ndarray) -> tuple[float, int]:
    """Share of groups whose best-scored grasp succeeded (ties: first row), and the number of groups."""
    hits, n = 0, 0
    for gname in np.unique(groups):
        idx = np.nonzero(groups == gname)[0]
        n += 1
        hits += int(y[idx[np.argmax(scores[idx])]] > 0.5)
    return (hits / n if n else float("nan")), n


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    if a.std() < 1e-12 or b.std() < 1e-12:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def calibrate(
    labels: Labels,
    method: Literal["linear", "nnls", "logistic"] = "linear",
    heldout_fraction: float = 0.3,
    seed: int = 0,
) -> dict[str, Any]:
    """Fit on a seeded split of groups, report held-out figures, then refit on all data.

    Returns a JSON-ready dict: ``weights`` (name -> value, refit on all rows), ``intercept``,
    ``method``, ``n_rows``, ``n_groups``, ``train``/``heldout`` (``correlation``, ``top1``,
    ``n_groups``), and the same held-out figures for the default weights and for raw-only.
    """
    if len(labels) < len(COMPONENTS) + 2:
        raise InputError(f"need at least {len(COMPONENTS) + 2} labelled grasps to fit {len(COMPONENTS)} weights, "
                         f"got {len(labels)}")
    if labels.y.min() == labels.y.max():
        raise InputError("labels are all successes or all failures; a fit needs both outcomes")
    if not 0.0 <= heldout_fraction < 1.0:
        raise InputError(f"heldout_fraction must be in [0, 1), got {heldout_fraction}")
    names = np.unique(labels.groups)
    rng = np.random.default_rng(seed)
    shuffled = rng.permutation(names)
    n_held = round(heldout_fraction * len(names))
    if heldout_fraction > 0 and len(names) >= 2:
        n_held = min(max(n_held, 1), len(names) - 1)
    held = np.isin(labels.groups, shuffled[:n_held])
    train = ~held
    if labels.y[train].min() == labels.y[train].max():
        train = np.ones(len(labels), dtype=bool)
    w, b = fit_weights(labels.X[train], labels.y[train], method)

    def figures(weights: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
        if not mask.any():
            return {"correlation": None, "top1": None, "n_groups": 0}
        s = labels.X[mask] @ weights
        top1, ng = top1_accuracy(s, labels.y[mask], labels.groups[mask])
        corr = _corr(s, labels.y[mask])
        return {"correlation": None if not np.isfinite(corr) else corr, "top1": top1, "n_groups": ng}

    default = ScoreWeights().as_array()
    raw_only = np.eye(len(COMPONENTS))[0]
    w_all, b_all = fit_weights(labels.X, labels.y, method)
    return {
        "method": method,
        "weights": {c: float(v) for c, v in zip(COMPONENTS, w_all, strict=True)},
        "intercept": b_all,
        "n_rows": len(labels),
        "n_groups": len(names),
        "success_rate": float(labels.y.mean()),
        "train": figures(w, train),
        "heldout": figures(w, held),
        "heldout_default_weights": figures(default, held),
        "heldout_raw_only": figures(raw_only, held),
        "split_seed": seed,
        "heldout_fraction": heldout_fraction,
        "fold_weights": {c: float(v) for c, v in zip(COMPONENTS, w, strict=True)},
        "fold_intercept": b,
    }
