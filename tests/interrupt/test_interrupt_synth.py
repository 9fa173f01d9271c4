"""``transgrasp synth`` killed mid-run (SIGTERM, then SIGKILL of the rerun) resumes and loses nothing.

Sample folders appear whole (staged, then renamed); a rerun skips the finished ones, clears the staging a
kill left and ends with the bytes of an uninterrupted run.
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from interrupt_kit import assert_clean_sigterm, assert_complete, mtimes, signal_when, snapshot

from transgrasp.cli import main

N_SCENES = 6
ARGS = ["synth", "--scenes", str(N_SCENES), "--resolution", "64x48", "--spp", "4", "--scenario", "single"]


def _samples(out: Path) -> list[Path]:
    return sorted(p for p in out.glob("s0_*") if (p / "meta.json").is_file())


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("synth_ref")
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


def test_synth_killed_twice_resumes_to_the_uninterrupted_bytes(reference, tmp_path, capsys) -> None:
    out = tmp_path / "data"
    argv = [*ARGS, "--out", str(out)]

    code, err = signal_when(argv, lambda: len(_samples(out)) >= 2, signal.SIGTERM, tmp_path / "logs")
    assert_clean_sigterm(code, err, "synth")
    assert assert_complete(out) == []  # SIGTERM unwinds: no staging folder is left
    first = len(_samples(out))
    assert 2 <= first < N_SCENES and not (out / "annotations.json").exists()

    code, _ = signal_when(argv, lambda: len(_samples(out)) > first, signal.SIGKILL, tmp_path / "logs")
    assert code == -signal.SIGKILL
    # SIGKILL may leave a hidden staging folder (``.<sample>.<random>.tmp``), never a partial sample
    assert all(p.name.startswith(".s0_") for p in assert_complete(out))
    second = len(_samples(out))
    assert first < second < N_SCENES
    before = mtimes(out)

    capsys.readouterr()
    assert main(argv) == 0
    assert f"{N_SCENES - second} generated (0 redone), {second} already there" in capsys.readouterr().err
    assert not list(out.rglob(".*"))  # the rerun cleared what the kill left
    after = mtimes(out)
    assert {k: after[k] for k in before} == before  # finished samples untouched
    assert snapshot(out) == snapshot(reference)
