"""Start a real ``transgrasp`` command, signal it once it has done some of its work, and check what it left.

The kill tests of synth, train and trials share these: a child process (``python -m transgrasp``), a poll
of the output folder (no fixed sleeps: the machine is shared), a check that every file there is complete,
and a byte-level snapshot of a folder to compare a resumed run with an uninterrupted one.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

SIGTERM_EXIT = 143
"""``transgrasp``'s exit code on SIGTERM (128 + 15, as a shell reports a process SIGTERM killed)."""


def signal_when(
    argv: Sequence[str], ready: Callable[[], bool], sig: signal.Signals, logs: Path, timeout_s: float = 240.0
) -> tuple[int, str]:
    """Run ``transgrasp *argv`` in a child process, send ``sig`` as soon as ``ready()`` holds; (exit code, stderr).

    Fails the test when the command ends before ``ready()`` or before the signal lands (the command's
    work must outlast the poll by far: size the run so the rest takes seconds).
    """
    logs.mkdir(parents=True, exist_ok=True)
    name = f"{argv[0]}_{sig.name}_{time.monotonic_ns()}"
    out_path, err_path = logs / f"{name}.out", logs / f"{name}.err"
    env = {k: v for k, v in os.environ.items() if k != "TRANSGRASP_TRACEBACK"}
    with out_path.open("w") as out, err_path.open("w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "transgrasp", *argv], stdout=out, stderr=err, env=env)
        try:
            deadline = time.monotonic() + timeout_s
            while not ready():
                if proc.poll() is not None:
                    pytest.fail(f"transgrasp {argv[0]} ended (exit {proc.returncode}) before the signal was due:\n"
                                + err_path.read_text()[-3000:])
                if time.monotonic() > deadline:
                    pytest.fail(f"transgrasp {argv[0]} did not reach the signal point in {timeout_s} s")
                time.sleep(0.02)
            proc.send_signal(sig)
            code = proc.wait(timeout=timeout_s)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    stderr = err_path.read_text()
    if code == 0:
        pytest.fail(f"transgrasp {argv[0]} finished before {sig.name} landed; give it more work:\n{stderr[-2000:]}")
    return code, stderr


def assert_clean_sigterm(code: int, stderr: str, command: str) -> None:
    """Exit 143 and one last line that names the command and how to resume; no traceback."""
    assert code == SIGTERM_EXIT, stderr[-3000:]
    assert "Traceback" not in stderr, stderr[-3000:]
    last = stderr.strip().splitlines()[-1]
    assert last.startswith(f"transgrasp {command}: terminated (SIGTERM); "), last


def hidden_entries(root: Path) -> list[Path]:
    """Hidden files and folders anywhere under ``root`` (the staging of atomic writes)."""
    return sorted(p for p in root.rglob(".*"))


def assert_complete(root: Path) -> list[Path]:
    """Every visible file under ``root`` opens as what its suffix says it is; returns the hidden entries.

    Images decode, JSON (and every JSON line) parses, YAML loads, safetensors and torch state load,
    CSV parses. A hidden entry is staging that only a killed process leaves (the caller judges it).
    """
    from transgrasp.core.io import cv2, imread_checked

    hidden = hidden_entries(root)
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        if any(part.startswith(".") for part in path.relative_to(root).parts):
            continue
        suffix = path.suffix
        try:
            if suffix == ".png":
                imread_checked(path, cv2().IMREAD_UNCHANGED, "an image")
            elif suffix == ".json":
                json.loads(path.read_text())
            elif suffix == ".jsonl":
                for line in path.read_text().splitlines():
                    json.loads(line)
                assert path.read_text().endswith("\n") or path.stat().st_size == 0
            elif suffix == ".yaml":
                import yaml

                yaml.safe_load(path.read_text())
            elif suffix == ".safetensors":
                from safetensors.torch import load_file

                load_file(str(path))
            elif suffix == ".pt":
                import torch

                torch.load(path, map_location="cpu", weights_only=True)
            elif suffix == ".csv":
                with path.open(newline="") as fh:
                    list(csv.DictReader(fh))
            else:
                pytest.fail(f"unexpected output file {path}: add its check to assert_complete")
        except Exception as exc:  # any failure to load is a corrupt file
            pytest.fail(f"{path} is not a complete {suffix} file: {type(exc).__name__}: {exc}")
    return hidden


def snapshot(root: Path, skip: Callable[[Path], bool] = lambda p: False) -> dict[str, bytes]:
    """``{relative path: bytes}`` of every file under ``root`` (minus ``skip``)."""
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and not skip(p.relative_to(root))
    }


def mtimes(root: Path) -> dict[str, int]:
    """``{relative path: st_mtime_ns}`` of every file under ``root``: a skipped unit's files keep theirs."""
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in sorted(root.rglob("*")) if p.is_file()}


def write_toy_dataset(root: Path, n: int, size: tuple[int, int] = (64, 48), seed: int = 0) -> None:
    """``n`` synthetic-format samples: noise with one bright upright 'beaker' and a raw depth with holes on it."""
    from transgrasp.core.camera import CameraIntrinsics
    from transgrasp.datasets.synthetic import write_sample

    w, h = size
    f = 615.0 * w / 640.0
    K = CameraIntrinsics(f, f, (w - 1) / 2, (h - 1) / 2, w, h)
    rng = np.random.default_rng(seed)
    for i in range(n):
        rgb = rng.integers(0, 90, (h, w, 3)).astype(np.uint8)
        x0, y0 = int(rng.integers(4, w // 2)), int(rng.integers(4, h // 3))
        ids = np.zeros((h, w), np.uint16)
        ids[y0 : y0 + h // 2, x0 : x0 + w // 4] = 1
        glass = ids == 1
        rgb[glass] = np.clip(rgb[glass].astype(int) + 140, 0, 255).astype(np.uint8)
        gt = np.full((h, w), 0.75, np.float32)
        gt[glass] = 0.6
        raw = gt.copy()
        raw[glass & (rng.random((h, w)) < 0.5)] = 0.0
        raw[glass & (raw > 0)] = 0.75  # the sensor sees through the glass
        write_sample(
            root, f"{i:06d}", rgb=rgb, depth_raw_m=raw, depth_gt_m=gt,
            normals_gt=np.full((h, w, 3), np.nan, np.float32), instance_ids=ids,
            meta={"intrinsics": K.to_dict(), "objects": [{"id": 1, "type": "beaker", "transparent": True}]},
        )
