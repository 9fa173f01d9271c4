"""``transgrasp trials`` killed mid-campaign (SIGTERM, then SIGKILL of the rerun) resumes and loses nothing.

Each finished trial is a record in ``OUT/records/``; a rerun loads them and runs the rest, so the final
``trials.json`` is byte-identical to an uninterrupted run's and ``trials_details.json`` equal but for timings.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
from interrupt_kit import assert_clean_sigterm, assert_complete, mtimes, signal_when

from transgrasp.cli import main

N_TRIALS = 6
ARGS = ["trials", "--trials", str(N_TRIALS), "--seed", "3", "--strategy", "refined",
        "--set", "width=160", "--set", "height=120", "--set", "n_seeds=64"]


def _records(out: Path) -> list[Path]:
    return sorted((out / "records").glob("trial_*.json"))


def _without_timings(details: dict) -> dict:
    trials = [{k: v for k, v in t.items() if k != "timings_s"} for t in details["trials"]]
    return {**{k: v for k, v in details.items() if k != "wall_time_s"}, "trials": trials}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("trials_ref")
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


def test_trials_killed_twice_resume_to_the_uninterrupted_result(reference, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = [*ARGS, "--out", str(out)]

    code, err = signal_when(argv, lambda: len(_records(out)) >= 2, signal.SIGTERM, tmp_path / "logs")
    assert_clean_sigterm(code, err, "trials")
    assert assert_complete(out) == []  # SIGTERM unwinds: no staging file is left
    first = len(_records(out))
    assert 2 <= first < N_TRIALS and not (out / "trials.json").exists()

    code, _ = signal_when(argv, lambda: len(_records(out)) > first, signal.SIGKILL, tmp_path / "logs")
    assert code == -signal.SIGKILL
    # SIGKILL may leave a hidden staging file (``.trial_000003.json.<random>.json``), never a visible partial one
    assert all(p.name.startswith(".trial_") for p in assert_complete(out))
    second = len(_records(out))
    assert first < second < N_TRIALS
    before = mtimes(out / "records")

    capsys.readouterr()
    assert main(argv) == 0
    assert f"{second} of {N_TRIALS} trials loaded from {out / 'records'}" in capsys.readouterr().out
    assert not list(out.rglob(".*"))  # the rerun cleared what the kill left
    after = mtimes(out / "records")
    assert {k: after[k] for k in before} == before  # finished trials were loaded, not run again
    assert len(after) == N_TRIALS
    assert (out / "trials.json").read_bytes() == (reference / "trials.json").read_bytes()
    got = json.loads((out / "trials_details.json").read_text())
    want = json.loads((reference / "trials_details.json").read_text())
    assert _without_timings(got) == _without_timings(want)
