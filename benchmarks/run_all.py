"""Run every ``benchmarks/bench_*.py`` and collect their JSON under ``--out``.

Each benchmark module defines ``run() -> dict`` (figures in SI units, names saying
the unit, e.g. ``"ms_per_1000"``) and is run in its own process so one module's
thread settings or memory peak cannot colour another's.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--only", nargs="*", help="benchmark names (bench_<name>.py) to run")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    failed = []
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem.removeprefix("bench_")
        if args.only and name not in args.only:
            continue
        print(f"[bench] {name} ...", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(path), "--out", str(args.out / f"{name}.json")])
        print(f"[bench] {name}: {'ok' if proc.returncode == 0 else 'FAILED'} in {time.perf_counter() - t0:.1f} s")
        if proc.returncode:
            failed.append(name)
    summary = {
        "machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine()},
        "results": {p.stem: json.loads(p.read_text()) for p in sorted(args.out.glob("*.json")) if p.stem != "summary"},
        "failed": failed,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
