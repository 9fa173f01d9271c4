"""What the training kill tests compare: the latest checkpoint, metrics rows, a run folder against another."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from interrupt_kit import snapshot

from transgrasp.checkpoint import STATE_NAME


def latest_step(run: Path) -> int:
    """Step of the newest complete checkpoint of ``run`` (0 = none yet)."""
    from transgrasp.checkpoint import latest_checkpoint

    latest = latest_checkpoint(run)
    return 0 if latest is None else int(latest.name.split("_")[1])


def logged_past_checkpoint(run: Path, after: int = 0) -> bool:
    """True once ``run``'s latest checkpoint is past step ``after`` and a metrics row is past that checkpoint: a
    kill now leaves rows the resumed run must drop (it logs those steps again). Poll-safe (a torn line is skipped)."""
    latest = latest_step(run)
    if latest <= after:
        return False
    path = run / "metrics.jsonl"
    for line in path.read_text().splitlines() if path.is_file() else []:
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if int(row.get("eval", row)["step"]) > latest:
            return True
    return False


def steps_logged(run: Path) -> list[tuple[int, str]]:
    """``(step, raw line)`` of every ``metrics.jsonl`` row (eval rows included)."""
    path = run / "metrics.jsonl"
    rows = []
    for line in path.read_text().splitlines() if path.is_file() else []:
        row = json.loads(line)
        rows.append((int(row.get("eval", row)["step"]), line))
    return rows


def _without_elapsed(line: str) -> dict:
    return {k: v for k, v in json.loads(line).items() if k != "elapsed_s"}


def _same_value(a: Any, b: Any) -> bool:
    import torch

    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same_value(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same_value(x, y) for x, y in zip(a, b))
    return bool(a == b)


def assert_same_run(run: Path, ref: Path, kept_rows: list[tuple[int, str]]) -> None:
    """``run`` (resumed) holds ``ref``'s (uninterrupted) files: the same bytes of weights, configs and kept
    checkpoints, trainer states of equal value (``torch.save`` stamps each file with a random serialisation id),
    metrics rows equal but for ``elapsed_s`` and beginning with ``kept_rows`` verbatim (steps not run again)."""
    import torch

    def by_value(p: Path) -> bool:
        return p.name in ("metrics.jsonl", STATE_NAME)

    assert snapshot(run, skip=by_value) == snapshot(ref, skip=by_value)
    states = sorted(p.relative_to(run) for p in run.rglob(STATE_NAME))
    assert states == sorted(p.relative_to(ref) for p in ref.rglob(STATE_NAME))
    for rel in states:
        got, want = (torch.load(r / rel, map_location="cpu", weights_only=True) for r in (run, ref))
        assert _same_value(got, want), f"{rel} differs"
    got, want = steps_logged(run), steps_logged(ref)
    assert [_without_elapsed(x) for _, x in got] == [_without_elapsed(x) for _, x in want]
    assert got[: len(kept_rows)] == kept_rows
