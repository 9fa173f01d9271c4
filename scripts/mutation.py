"""Mutation testing of the safety-critical modules: the gate subset and the survivor report.

    python scripts/mutation.py gates     # mutmut on the gate subset only, exit 1 on a survivor (make mutate-gates, CI)
    python scripts/mutation.py report    # per-module table + survivors -> benchmarks/results/mutation.{json,md}

Run from the repository root after (or as part of) ``mutmut run``; the configuration is ``[tool.mutmut]`` in
pyproject.toml. A surviving mutant listed in ``scripts/mutation_equivalents.toml`` (matched by its function and
the mutated line, so renumbering does not break the match) is counted as *equivalent* with the reason given there.
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import hashlib
import json
import os
import re
import shutil
import sys
import time
import tomllib
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EQUIVALENTS = ROOT / "scripts" / "mutation_equivalents.toml"
GATES_DIR = ROOT / "mutants-gates"
"""Work folder of the gate subset: links to src/ and tests/ and a pyproject.toml whose [tool.mutmut] mutates only
the gate modules and selects only the tests of GATE_TESTS, so its stats run takes seconds, not minutes."""
GATE_TESTS = ("tests/grasp/test_grasp_mutation_refine.py", "tests/grasp/test_grasp_mutation_quality.py",
              "tests/core/test_core_camera.py", "tests/core/test_core_mutation_camera.py",
              "tests/core/test_core_io.py", "tests/core/test_core_mutation_io.py",
              "tests/core/test_core_mutation_io_files.py")
"""The tests the gate mutants run: each mutant runs only those of them that reached its function (mutmut's stats)."""

GATE_PYTEST_ARGS = ("-p", "no:logging", "-p", "no:unraisableexception")
"""Added to [tool.mutmut]'s pytest arguments in the gate run: every mutant starts a pytest session, and these two
plugins (log capture around each test, two full garbage collections per session) cost time and no verdict (no gate
test uses caplog or relies on unraisable-exception warnings)."""
GATE_TIMEOUT_MULTIPLIER = 15.0
"""mutmut's default, written out. A mutant whose tests took t s in the stats run is stopped after (t + 1 s) x 15 of
wall time or twice that of CPU time and counts as a timeout (detected: it looped). The gate tests take well under
2 s per function, so a killed or surviving mutant finishes far inside that even on a loaded machine; a timeout never
fails the gate, and only a mutant 15x slower than the tests could be mistaken for one."""
ALL = None
"""Every line of the function (signature and body)."""
# The gate subset (make mutate-gates, CI): file -> function -> statements. A function is named as in the source
# ("fn", "Class.method"; nested functions count as part of theirs); ALL takes every line of it, otherwise a
# statement is taken when one of the patterns matches it (re.search on its text with whitespace collapsed; for an
# if/for/while only its header). Found with ast on every run, so edits elsewhere do not move the selection; a
# function or pattern that finds nothing, or a function left without a mutant (mutmut 3 skips decorated ones), is
# an error, not a smaller gate. Each is a safety gate, a refusal count or a unit convention whose silent change
# moves or keeps a gripper where it must not.
GATES: dict[str, dict[str, tuple[str, ...] | None]] = {
    "src/transgrasp/grasp/refine.py": {
        "score_grasps": (
            # stage A: the width, tilt and centroid-offset gates
            r'^comp\["tilt_deg"\] =', r'^fail\["(width|tilt|centroid_offset)"\] =', r"^ok_a = ",
            # stage B: no contact, the observed/inferred-contact gate, collisions along the approach path
            r"^gate_inferred = ", r'^fail\["no_contact"\]\[idx\] =', r"^if contact_observed is not None",
            r"^seen = ", r'^comp\["observed_contacts"\]\[idx\] =', r"^if gate_inferred",
            r'^fail\["inferred_contacts"\]\[idx\] =', r"^if cfg\.gates\.reject_(collisions|q1_zero)",
            r"^hit = ", r'^fail\["collision"\]\[idx\] =',
            # Q1 = 0 by both routes: the friction-cone test (stage B) and the hull (stage C), and what still waits
            # (not stage C's `ok_b[idx] = False`: its `True` mutant only loops the branch-and-bound forever, a timeout
            # that would cost half a minute of the budget)
            r"^q\[idx\[(~con\.valid|zero)\]\] = 0\.0", r"^zero = con\.valid", r"^gated = ",
            r"^ok_b\[idx\] = gated", r'^fail\["q1_zero"\]\[idx\] =',
            # the exhaustive and the branch-and-bound paths to Q1, and the final pass mask
            r"^if cfg\.top_k is None", r"^stage_[bc]\(np\.(arange|nonzero)", r"^passed_now = ", r"^passed = ",
        ),
        # no passing grasp -> a refusal with every gate's count (not the wording of its message)
        "ScoredGrasps.choose": ALL,
        "ScoredGrasps.refusal": (r"^counts = ", r"^if len\(self\) == 0", r"^return Refusal\("),
    },
    "src/transgrasp/grasp/gripper.py": {
        # the approach path: every retreated pose is tested, a hit at any of them is a collision (not the defaults,
        # which the refiner overrides, nor the empty-input return, which decides no grasp)
        "gripper_path_collides": (r"^approach = ", r"^t_all = ", r"^return _collides_any\("),
    },
    "src/transgrasp/grasp/quality.py": {
        # Q1 = 0 without a hull: the contact line must lie inside both friction cones
        "line_in_friction_cones": (r"^(line|length|ok|u|cos_b) = ", r"^ok &= "),
        # Q1 = 0 from the hull: no contact, a degenerate hull, the origin on or outside it (not the reason strings)
        "ferrari_canny_q1": (r"^q = np\.zeros", r"^for i in ", r"^if (not np\.all|hull is None|dist\.min)",
                             r"^continue$", r"^(hull|dist) = ", r"^q\[i\] = "),
    },
    "src/transgrasp/core/camera.py": {"CameraIntrinsics.scaled": ALL},
    "src/transgrasp/core/io.py": {
        "depth_to_uint16": ALL,
        "depth_from_uint16": ALL,
        "_check_depth_scale": ALL,
        "write_depth_png": (r"^units = depth_to_uint16\(",),
        "read_depth_png": (r"^return depth_from_uint16\(",),
        "read_depth_exr": (r"^_check_depth_scale\(", r"^metres = "),
        "read_depth": (r"^if depth_scale is not None:$", r"^_check_depth_scale\(", r"^units = ",
                       r"^(float|integer)_units = ", r"^metres = ", r"^return read_depth_exr\("),
    },
}

STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no_tests", 33: "no_tests", 34: "skipped", 36: "timeout",
          37: "killed", 24: "timeout", -24: "timeout", 152: "timeout", -11: "crashed", None: "not_checked",
          2: "interrupted"}
"""mutmut exit codes: -24 is SIGXCPU (the CPU-time limit: the mutant looped), -11 a segfault of the test run."""
COLUMNS = ("mutants", "killed", "equivalent", "timeout", "crashed", "survived", "no_tests", "not_checked", "other")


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


def _statement_lines(tree: ast.AST, source: str) -> list[tuple[str, range]]:
    """(text with whitespace collapsed, its lines) of every statement under ``tree``; an if/for/while/with gives
    its header only (its body's statements come on their own)."""
    lines = source.splitlines()
    out: list[tuple[str, range]] = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.stmt) or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        if isinstance(node, (ast.If, ast.While)):
            end = node.test.end_lineno or node.lineno
        elif isinstance(node, ast.For):
            end = node.iter.end_lineno or node.lineno
        elif isinstance(node, ast.With):
            end = max(item.context_expr.end_lineno or node.lineno for item in node.items)
        else:
            end = node.end_lineno or node.lineno
        text = " ".join(ln.strip() for ln in lines[node.lineno - 1: end])
        out.append((re.sub(r"\s+", " ", text), range(node.lineno, end + 1)))
    return out


def _find_function(tree: ast.Module, qualname: str) -> ast.FunctionDef | None:
    scope: list[ast.stmt] = tree.body
    *outer, name = qualname.split(".")
    for cls in outer:
        found = [n for n in scope if isinstance(n, ast.ClassDef) and n.name == cls]
        if not found:
            return None
        scope = found[0].body
    hits = [n for n in scope if isinstance(n, ast.FunctionDef) and n.name == name]
    return hits[0] if hits else None


def gate_lines(base: Path = ROOT) -> dict[str, dict[str, set[int]]]:
    """file -> function -> source lines of the gate subset (``GATES``), found with ast in the current source.

    Raises:
        ValueError: a function in GATES is missing, or one of its patterns matches no statement in it.
    """
    out: dict[str, dict[str, set[int]]] = {}
    for path, functions in GATES.items():
        source = (base / path).read_text()
        tree = ast.parse(source)
        out[path] = {}
        for qualname, patterns in functions.items():
            fn = _find_function(tree, qualname)
            if fn is None:
                raise ValueError(f"GATES: no function {qualname} in {path} (renamed? update scripts/mutation.py)")
            if patterns is ALL:
                out[path][qualname] = set(range(fn.lineno, (fn.end_lineno or fn.lineno) + 1))
                continue
            statements = _statement_lines(fn, source)
            lines: set[int] = set()
            for pattern in patterns:
                rx = re.compile(pattern)
                hit = [span for text, span in statements if rx.search(text)]
                if not hit:
                    raise ValueError(f"GATES: {pattern!r} matches no statement of {qualname} in {path} "
                                     "(edited? update scripts/mutation.py)")
                for span in hit:
                    lines.update(span)
            out[path][qualname] = lines
    return out


def _gates_workdir(fingerprint: str) -> Path:
    """``mutants-gates/`` with links to src/ and tests/ and a pyproject.toml for the gate subset. Its mutmut cache
    (``mutants-gates/mutants``) is dropped when the selection or the test list changed: mutmut numbers mutants
    within a function, so a new selection in an unchanged function would inherit another mutant's verdict."""
    GATES_DIR.mkdir(exist_ok=True)
    for name in ("src", "tests"):
        link = GATES_DIR / name
        if not link.exists():
            link.symlink_to(ROOT / name, target_is_directory=True)
    stamp = GATES_DIR / "selection.sha256"
    if not stamp.is_file() or stamp.read_text() != fingerprint:
        shutil.rmtree(GATES_DIR / "mutants", ignore_errors=True)
        stamp.write_text(fingerprint)
    text = (ROOT / "pyproject.toml").read_text()
    head, sep, tail = text.partition("\n[tool.mutmut]\n")
    rest = tail[tail.find("\n[") + 1:] if sep and "\n[" in tail else ""
    only = "".join(f'    "{p}",\n' for p in GATES)
    tests = "".join(f'    "{t}",\n' for t in GATE_TESTS)
    gate_cfg = (f"\n[tool.mutmut]\nsource_paths = [\"src/\"]\nonly_mutate = [\n{only}]\n"
                f"pytest_add_cli_args_test_selection = [\n{tests}]\n"
                f"pytest_add_cli_args = {json.dumps([*_config().get('pytest_add_cli_args', []), *GATE_PYTEST_ARGS])}\n"
                f"timeout_multiplier = {GATE_TIMEOUT_MULTIPLIER}\ntimeout_constant = 1.0\n")
    new = head + gate_cfg + ("\n" + rest if rest else "")
    cfg = GATES_DIR / "pyproject.toml"
    if not cfg.is_file() or cfg.read_text() != new:
        cfg.write_text(new)
    return GATES_DIR


def cmd_gates(args: argparse.Namespace) -> int:
    """Run mutmut on the gate subset only: mutants are generated on the GATES lines and nowhere else.

    mutmut 3 can restrict generation to the lines its coverage run reports (``mutate_only_covered_lines``); the gate
    run hands it the GATES lines as those "covered lines" instead, in process, so the other ~2,400 mutants of these
    files are never generated, compiled or run.
    """
    t0 = time.monotonic()
    selected = gate_lines()
    fingerprint = hashlib.sha256(json.dumps(
        [GATE_TESTS, {p: {f: sorted(v) for f, v in fns.items()} for p, fns in selected.items()}],
        sort_keys=True).encode()).hexdigest()
    work = _gates_workdir(fingerprint)
    os.chdir(work)  # mutmut reads ./pyproject.toml and writes ./mutants
    import mutmut.__main__ as mutmut_main
    from mutmut.configuration import reset_config
    from mutmut.state import state

    if not hasattr(mutmut_main, "store_lines_covered_by_tests") or not hasattr(state(), "_covered_lines"):
        print(f"mutmut {mutmut_main.__dict__.get('__version__', '?')} lacks the covered-lines hook of 3.10; "
              "install requirements-dev.txt", file=sys.stderr)
        return 2
    reset_config()
    lines = {str((work / "mutants" / path).resolve()): set().union(*fns.values()) for path, fns in selected.items()}

    def gate_lines_only() -> None:
        state()._covered_lines = lines

    mutmut_main.store_lines_covered_by_tests = gate_lines_only
    try:
        mutmut_main.cli.main(["run", "--max-children", str(args.max_children)], standalone_mode=False)
    except SystemExit as exc:  # mutmut exits 1 when its clean or forced-fail run fails
        if exc.code:
            return int(exc.code) if isinstance(exc.code, int) else 1
    wanted = {_mutmut_function(path, f) for path, fns in selected.items() for f in fns}
    found: Counter = Counter(_function_of(n) for path in GATES for n in _load(path, work))
    stray = sorted(set(found) - wanted)
    empty = sorted(wanted - set(found))
    if stray or empty:
        print(f"gate subset: mutants outside GATES in {stray}, none in {empty} (decorated? mutmut skips those)",
              file=sys.stderr)
        return 1
    rc = cmd_report(args, scope="gates", base=work)
    print(f"gate subset: {sum(found.values())} mutants in {len(found)} functions, "
          f"{time.monotonic() - t0:.0f} s")
    return rc


def _mutmut_function(path: str, qualname: str) -> str:
    return f"{_module_of(path)}.{qualname}"


def cmd_report(args: argparse.Namespace, scope: str = "all", base: Path = ROOT) -> int:
    table = _equivalents()
    rows: dict[str, Counter] = {}
    survivors: list[dict] = []
    equivalent: list[dict] = []
    for path in _config(base)["only_mutate"]:
        counts: Counter = Counter()
        for name, code in sorted(_load(path, base).items()):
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
    out = {"scope": scope, "columns": list(COLUMNS),
           "modules": {m: {c: int(r[c]) for c in COLUMNS} for m, r in rows.items()},
           "total": {c: int(total[c]) for c in COLUMNS}, "survivors": survivors, "equivalent": equivalent}
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    stem = "mutation_gates" if scope == "gates" else "mutation"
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
    unchecked = int(total["not_checked"] + total["other"])
    if unchecked:
        print(f"{unchecked} mutants without a verdict (not checked, interrupted or an unknown exit code)")
    return 1 if (args.strict and (survivors or unchecked)) else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=("gates", "report"))
    p.add_argument("--max-children", type=int, default=1, help="mutmut workers (1 on a shared 2-core machine)")
    p.add_argument("--show", type=int, default=40, help="survivors to print")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when a non-equivalent mutant survives or a mutant has no verdict")
    args = p.parse_args()
    os.chdir(ROOT)
    return cmd_gates(args) if args.command == "gates" else cmd_report(args)


if __name__ == "__main__":
    raise SystemExit(main())
