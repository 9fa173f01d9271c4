"""Mutation testing of the safety-critical modules: the gate subset and the survivor report.

    python scripts/mutation.py gates     # run mutmut on the fixed gate subset only (make mutate-gates)
    python scripts/mutation.py report    # per-module table + survivors -> benchmarks/results/mutation.{json,md}

Run from the repository root after (or as part of) ``mutmut run``; the configuration is ``[tool.mutmut]`` in
pyproject.toml. A surviving mutant listed in ``scripts/mutation_equivalents.toml`` (matched by its function and
the mutated line, so renumbering does not break the match) is counted as *equivalent* with the reason given there.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import subprocess
import sys
import time
import tomllib
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EQUIVALENTS = ROOT / "scripts" / "mutation_equivalents.toml"
GATES_DIR = ROOT / "mutants-gates"
"""Work folder of the gate subset: links to src/ and tests/ and a pyproject.toml whose [tool.mutmut] mutates only
the gate modules and selects only their mutation tests, so its stats run takes seconds, not minutes."""
GATE_TESTS = ("tests/grasp/test_grasp_mutation_refine.py", "tests/grasp/test_grasp_mutation_quality.py",
              "tests/core/test_core_mutation_camera.py")

# The gate subset (make mutate-gates): mutants on these source lines, file by file. Each is a safety gate, a
# refusal count or a unit/frame convention whose silent change moves or keeps a gripper where it must not.
GATE_LINES: dict[str, tuple[str, ...]] = {
    "src/transgrasp/grasp/refine.py": (
        r'fail\["(width|tilt|centroid_offset)"\] =',
        r"ok_a = ",
        r'fail\["no_contact"\]\[idx\] =',
        r'fail\["collision"\]\[idx\] =',
        r"if cfg\.gates\.reject_(collisions|q1_zero)",
        r'fail\["q1_zero"\]\[idx\] =',
        r"gated = ",
        r"ok_b\[idx\] = ",
        r"zero = con\.valid",
        r"q\[idx\[(zero|~con\.valid)\]\] = 0\.0",
        r"passed(_now)? = ",
        r'comp\["tilt_deg"\] =',
        r"counts = ",
    ),
    "src/transgrasp/core/camera.py": (r"(fx|fy|cx|cy)=\(?self\.", r"s[xy] = (width|height) / self\."),
    "src/transgrasp/grasp/quality.py": (r"ok &= \(np\.einsum", r"if dist\.min\(\) <= ", r"cos_b = "),
}
GATE_SEED = "transgrasp.grasp.refine.xǁScoredGraspsǁrefusal*"
"""A first, small pattern: ``mutmut run`` generates every mutant and collects test stats before running it."""

STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no_tests", 33: "no_tests", 34: "skipped", 36: "timeout",
          37: "killed", 24: "timeout", -24: "timeout", 152: "timeout", -11: "crashed", None: "not_checked",
          2: "interrupted"}
"""mutmut exit codes: -24 is SIGXCPU (the CPU-time limit: the mutant looped), -11 a segfault of the test run."""
COLUMNS = ("mutants", "killed", "equivalent", "timeout", "crashed", "survived", "no_tests", "not_checked", "other")


def _mutmut() -> list[str]:
    return [str(Path(sys.executable).parent / "mutmut")]


def _config(base: Path = ROOT) -> dict:
    return tomllib.loads((base / "pyproject.toml").read_text())["tool"]["mutmut"]


def _module_of(path: str) -> str:
    return path.removeprefix("src/").removesuffix(".py").replace("/", ".")


def _function_of(mutant: str) -> str:
    """``pkg.mod.xǁClsǁmeth__mutmut_3`` -> ``pkg.mod.Cls.meth``; ``pkg.mod.x_fn__mutmut_3`` -> ``pkg.mod.fn``."""
    head = mutant.rsplit("__mutmut_", 1)[0]
    module, _, fn = head.rpartition(".")
    fn = fn.removeprefix("x_") if fn.startswith("x_") else fn.removeprefix("xǁ").replace("ǁ", ".")
    return f"{module}.{fn}"


def _diff_lines(mutant: str, path: str) -> tuple[list[str], list[str]]:
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    diff = get_diff_for_mutant(mutant, path=path)
    minus = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    plus = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return minus, plus


def _load(path: str, base: Path = ROOT) -> dict:
    meta = base / "mutants" / (path + ".meta")
    for _ in range(5):  # mutmut rewrites the file while it runs: retry a half-written read
        if not meta.is_file():
            return {}
        try:
            return json.loads(meta.read_text()).get("exit_code_by_key", {})
        except json.JSONDecodeError:
            time.sleep(0.2)
    raise RuntimeError(f"cannot read {meta}")


def _equivalents() -> list[dict]:
    if not EQUIVALENTS.is_file():
        return []
    return tomllib.loads(EQUIVALENTS.read_text()).get("equivalent", [])


def _match_equivalent(function: str, minus: list[str], plus: list[str], table: list[dict]) -> str | None:
    for e in table:
        if not fnmatch.fnmatchcase(function, e["function"]):
            continue
        if e["mutated"].strip() in plus and ("original" not in e or e["original"].strip() in minus):
            return str(e["reason"])
    return None


def gate_mutants(base: Path = ROOT) -> list[str]:
    """Names of the generated mutants on the gate lines."""
    names: list[str] = []
    for path, patterns in GATE_LINES.items():
        rx = [re.compile(p) for p in patterns]
        for name in _load(path, base):
            minus, _ = _diff_lines(name, path)
            if any(r.search(line) for r in rx for line in minus):
                names.append(name)
    return sorted(names)


def _gates_workdir() -> Path:
    """``mutants-gates/`` with links to src/ and tests/ and a pyproject.toml for the gate subset."""
    GATES_DIR.mkdir(exist_ok=True)
    for name in ("src", "tests"):
        link = GATES_DIR / name
        if not link.exists():
            link.symlink_to(ROOT / name, target_is_directory=True)
    text = (ROOT / "pyproject.toml").read_text()
    head, sep, tail = text.partition("\n[tool.mutmut]\n")
    rest = tail[tail.find("\n[") + 1:] if sep and "\n[" in tail else ""
    only = "".join(f'    "{p}",\n' for p in GATE_LINES)
    tests = "".join(f'    "{t}",\n' for t in GATE_TESTS)
    gate_cfg = (f"\n[tool.mutmut]\nsource_paths = [\"src/\"]\nonly_mutate = [\n{only}]\n"
                f"pytest_add_cli_args_test_selection = [\n{tests}]\n"
                f"pytest_add_cli_args = {json.dumps(_config().get('pytest_add_cli_args', []))}\n")
    new = head + gate_cfg + ("\n" + rest if rest else "")
    cfg = GATES_DIR / "pyproject.toml"
    if not cfg.is_file() or cfg.read_text() != new:
        cfg.write_text(new)
    return GATES_DIR


def cmd_gates(args: argparse.Namespace) -> int:
    work = _gates_workdir()
    os.chdir(work)  # mutmut reads ./pyproject.toml and writes ./mutants
    from mutmut.configuration import reset_config

    reset_config()
    run = [*_mutmut(), "run", "--max-children", str(args.max_children)]
    rc = subprocess.call([*run, GATE_SEED], cwd=work)  # generates the mutants, collects test stats
    if rc != 0:
        return rc
    names = gate_mutants(work)
    if not names:
        print("no gate mutants found: is [tool.mutmut] pointing at src/?", file=sys.stderr)
        return 1
    print(f"gate subset: {len(names)} mutants")
    rc = subprocess.call([*run, *names], cwd=work)
    if rc != 0:
        return rc
    return cmd_report(args, only=set(names) | _names_matching(GATE_SEED, work), base=work)


def _names_matching(pattern: str, base: Path = ROOT) -> set[str]:
    return {n for path in _config(base)["only_mutate"] for n in _load(path, base) if fnmatch.fnmatchcase(n, pattern)}


def cmd_report(args: argparse.Namespace, only: set[str] | None = None, base: Path = ROOT) -> int:
    table = _equivalents()
    rows: dict[str, Counter] = {}
    survivors: list[dict] = []
    equivalent: list[dict] = []
    for path in _config(base)["only_mutate"]:
        counts: Counter = Counter()
        for name, code in sorted(_load(path, base).items()):
            if only is not None and name not in only:
                continue
            status = STATUS.get(code, "other")
            counts["mutants"] += 1
            if status in ("survived", "no_tests"):
                minus, plus = _diff_lines(name, path)
                fn = _function_of(name)
                reason = _match_equivalent(fn, minus, plus, table)
                entry = {"mutant": name, "function": fn, "status": status, "original": minus, "mutated": plus}
                if reason is not None:
                    status = "equivalent"
                    equivalent.append({**entry, "reason": reason})
                else:
                    survivors.append(entry)
            counts[status if status in COLUMNS else "other"] += 1
        rows[_module_of(path)] = counts
    total: Counter = sum(rows.values(), Counter())
    out = {"scope": "gates" if only is not None else "all", "columns": list(COLUMNS),
           "modules": {m: {c: int(r[c]) for c in COLUMNS} for m, r in rows.items()},
           "total": {c: int(total[c]) for c in COLUMNS}, "survivors": survivors, "equivalent": equivalent}
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    stem = "mutation_gates" if only is not None else "mutation"
    (res / f"{stem}.json").write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")
    md = ["| module | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for m, r in rows.items():
        md.append(f"| `{m}` | " + " | ".join(str(r[c]) for c in COLUMNS) + " |")
    md.append("| **total** | " + " | ".join(f"**{total[c]}**" for c in COLUMNS) + " |")
    (res / f"{stem}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    print(f"\n{len(survivors)} surviving non-equivalent mutants, {len(equivalent)} equivalent "
          f"-> benchmarks/results/{stem}.json")
    for s in survivors[: args.show]:
        print(f"  {s['mutant']} ({s['status']}): {' | '.join(s['mutated']) or '(signature/decorator change)'}")
    return 1 if (args.strict and survivors) else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=("gates", "report"))
    p.add_argument("--max-children", type=int, default=1, help="mutmut workers (1 on a shared 2-core machine)")
    p.add_argument("--show", type=int, default=40, help="survivors to print")
    p.add_argument("--strict", action="store_true", help="exit 1 when a non-equivalent mutant survives")
    args = p.parse_args()
    os.chdir(ROOT)
    return cmd_gates(args) if args.command == "gates" else cmd_report(args)


if __name__ == "__main__":
    raise SystemExit(main())
