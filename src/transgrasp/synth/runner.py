"""Dataset generation runs: sharding, resuming, workers, progress, annotations, merging.

The sample format is :mod:`transgrasp.datasets.synthetic` (the one definition; this module
only calls its ``write_sample`` / ``check_sample`` / ``build_coco`` / ``merge_annotations``).

Guarantees
----------
- Sample ``k`` depends only on ``(seed, k)`` and the config, so runs, shards and worker
  counts give identical bytes, and ``--scenes 1`` is the first sample of ``--scenes 4``.
- A sample folder appears atomically (written to a temporary folder, then renamed).
- Resuming skips finished samples after checking they were made by the same settings;
  a corrupted folder is an error (or, with ``redo_corrupted``, regenerated).
- A killed run (SIGTERM, SIGKILL, a crash) leaves only complete sample folders and its hidden
  staging folders; the rerun removes the staging folders of its own samples (and, unsharded, of
  ``annotations.json``) before it starts, then generates what is missing.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from transgrasp.core.errors import InputError
from transgrasp.core.interrupt import check_stop
from transgrasp.core.io import discard_dir, remove_temporaries
from transgrasp.synth.config import SynthConfig, validate_config
from transgrasp.synth.generate import SCENARIOS, config_digest, generate_sample, sample_id

__all__ = ["RunSummary", "check_output_dir", "merge_datasets", "parse_shard", "run_synth", "shard_indices"]


@dataclass
class RunSummary:
    """What a run did. ``timings_s`` sums per-stage seconds over the samples generated."""

    out: Path
    generated: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    redone: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    wall_s: float = 0.0


def parse_shard(text: str | None) -> tuple[int, int]:
    """``"i/N"`` (0-based shard i of N) -> ``(i, N)``; None -> ``(0, 1)``."""
    if text is None:
        return 0, 1
    parts = str(text).split("/")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InputError(f"--shard {text!r} must look like i/N with integers, e.g. 0/4 (shards are 0-based)")
    i, n = int(parts[0]), int(parts[1])
    if n < 1 or not 0 <= i < n:
        raise InputError(f"--shard {text!r}: need 0 <= i < N (shards are numbered 0..N-1), got i={i}, N={n}")
    return i, n


def shard_indices(n_scenes: int, shard: tuple[int, int]) -> list[int]:
    """Sample indices of a shard: every N-th index starting at i (balanced, exact union over shards)."""
    i, n = shard
    return list(range(i, n_scenes, n))


def check_output_dir(out: str | Path) -> Path:
    """Create ``out`` if needed and check it is a writable folder."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder; choose a folder path")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output folder {out}: {exc.strerror}; choose a writable location") from exc
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"output folder {out} is not writable; choose another --out or fix its permissions")
    return out


def _expected(seed: int, index: int, scenario: str, width: int, height: int, digest: str) -> dict[str, Any]:
    return {"seed": seed, "index": index, "scenario": scenario, "width": width, "height": height, "digest": digest}


def _existing_state(out: Path, sid: str, expected: dict[str, Any]) -> str:
    """``"missing"``, ``"done"`` or ``"corrupt: <why>"``; raises when the sample belongs to other settings."""
    from transgrasp.datasets.synthetic import check_sample

    folder = out / sid
    if not folder.exists():
        return "missing"
    try:
        check_sample(out, sid)
        meta = json.loads((folder / "meta.json").read_text())
    except (InputError, OSError, ValueError) as exc:
        return f"corrupt: {exc}"
    got = {"seed": meta.get("seed"), "index": meta.get("index"), "scenario": meta.get("scenario"),
           "width": meta.get("intrinsics", {}).get("width"), "height": meta.get("intrinsics", {}).get("height"),
           "digest": meta.get("generator", {}).get("config_digest")}
    if got != expected:
        diff = {k: (got[k], expected[k]) for k in expected if got[k] != expected[k]}
        what = ", ".join(f"{k}: {a!r} vs now {b!r}" for k, (a, b) in diff.items())
        raise InputError(
            f"{folder} was generated with other settings ({what}); "
            "use a new --out folder, or the settings of the existing run"
        )
    return "done"


def _work(job: tuple[SynthConfig, str, int, int, str, int, int, bool]) -> tuple[str, dict[str, float]]:
    from transgrasp.datasets.synthetic import write_sample

    cfg, out, seed, index, scenario, width, height, overwrite = job
    s = generate_sample(cfg, seed=seed, index=index, scenario=scenario, width=width, height=height)
    check_stop()  # a sample generated while a stop arrived may be off: not kept (see transgrasp.core.interrupt)
    t0 = time.perf_counter()
    write_sample(out, s.sample_id, rgb=s.rgb, depth_raw_m=s.depth_raw_m, depth_gt_m=s.depth_gt_m,
                 normals_gt=s.normals_gt, instance_ids=s.instance_ids, meta=s.meta, depth_scale=cfg.depth_scale,
                 overwrite=overwrite)
    return s.sample_id, {**s.timings_s, "write_s": time.perf_counter() - t0}


def _init_worker(threads: int) -> None:
    import drjit as dr

    dr.set_thread_count(threads)


def run_synth(
    cfg: SynthConfig,
    out: str | Path,
    *,
    n_scenes: int,
    seed: int,
    scenario: str,
    width: int,
    height: int,
    workers: int = 1,
    shard: tuple[int, int] = (0, 1),
    redo_corrupted: bool = False,
    on_progress: Callable[[str, str], None] | None = None,
) -> RunSummary:
    """Generate samples ``shard_indices(n_scenes, shard)`` into ``out`` and (re)write ``annotations.json``.

    ``on_progress(sample_id, status)`` is called for each sample ("skipped", "generated", "redone").
    Settings are checked before anything is written.
    """
    from transgrasp.datasets.synthetic import build_coco, list_samples, write_annotations
    from transgrasp.synth.render import select_variant

    if scenario not in SCENARIOS:
        raise InputError(f"--scenario {scenario!r} is not one of {SCENARIOS}")
    if isinstance(n_scenes, bool) or int(n_scenes) != n_scenes or n_scenes < 1:
        raise InputError(f"--scenes must be a positive integer, got {n_scenes!r}")
    if int(workers) != workers or workers < 1:
        raise InputError(f"--workers must be a positive integer, got {workers!r}")
    if cfg.render.spp < 1:
        raise InputError(f"--spp must be a positive integer, got {cfg.render.spp}")
    validate_config(cfg)  # before any folder is made
    out = check_output_dir(out)
    select_variant(cfg.render.variant, cfg.render.fallback_variant)
    digest = config_digest(cfg)
    summary = RunSummary(out=out)
    t_start = time.perf_counter()
    jobs = []
    if shard[1] == 1:  # a sharded run may share ``out`` with live shards, whose annotations are being written
        remove_temporaries(out, "annotations.json.")
    for k in shard_indices(n_scenes, shard):
        sid = sample_id(seed, k)
        remove_temporaries(out, f"{sid}.")  # staging folders of a killed run (write_sample's ``.<id>.*``)
        state = _existing_state(out, sid, _expected(seed, k, scenario, width, height, digest))
        if state == "done":
            summary.skipped.append(sid)
            if on_progress:
                on_progress(sid, "skipped")
            continue
        if state.startswith("corrupt"):
            if not redo_corrupted:
                raise InputError(
                    f"sample folder {out / sid} is corrupted ({state[9:]}); delete it or pass --redo-corrupted "
                    "to regenerate it"
                )
            discard_dir(out / sid)
            summary.redone.append(sid)
        jobs.append((cfg, str(out), seed, k, scenario, width, height, False))
    status = {j[3]: ("redone" if sample_id(seed, j[3]) in summary.redone else "generated") for j in jobs}

    def _record(sid: str, timings: dict[str, float]) -> None:
        for key, v in timings.items():
            summary.timings_s[key] = summary.timings_s.get(key, 0.0) + v
        summary.generated.append(sid)
        if on_progress:
            on_progress(sid, status[int(sid.rsplit("_", 1)[1])])

    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            _record(*_work(job))
    else:
        threads = max(1, (os.cpu_count() or 1) // workers)
        ctx = mp.get_context("spawn")  # Dr.Jit's thread pool does not survive fork
        with ctx.Pool(workers, initializer=_init_worker, initargs=(threads,)) as pool:
            for result in pool.imap_unordered(_work, jobs):
                _record(*result)
    check_stop()
    coco = build_coco(out, list_samples(out))
    ann = out / "annotations.json"
    try:
        unchanged = ann.is_file() and json.loads(ann.read_text()) == json.loads(json.dumps(coco))
    except ValueError:  # a damaged annotations.json is simply rewritten
        unchanged = False
    if not unchanged:  # a finished run re-run touches nothing, not even the annotations' mtime
        write_annotations(out, coco)
    summary.wall_s = time.perf_counter() - t_start
    return summary


def merge_datasets(dirs: Sequence[str | Path], out: str | Path | None = None) -> Path:
    """One ``annotations.json`` over several generated folders (or rebuild one folder's in place).

    With one folder and no ``out``, its annotations are rebuilt from the sample folders.
    Otherwise each folder's annotations are rebuilt, then merged into ``out/annotations.json``
    with file names relative to ``out``.
    """
    from transgrasp.datasets.synthetic import build_coco, list_samples, merge_annotations, write_annotations

    if not dirs:
        raise InputError("--merge needs at least one dataset folder")
    paths = [Path(d) for d in dirs]
    for p in paths:
        if not p.is_dir():
            raise InputError(f"--merge: {p} is not a folder")
        write_annotations(p, build_coco(p, list_samples(p)))
    if out is None and len(paths) == 1:
        return paths[0] / "annotations.json"
    target = check_output_dir(out if out is not None else paths[0])
    merge_annotations([p / "annotations.json" for p in paths], target)
    return target / "annotations.json"
