"""``transgrasp`` command line: a thin layer over the library.

Each module in :mod:`transgrasp.commands` adds one sub-command (or a group) by
defining ``register(subparsers)``; the parser is assembled from them at call
time, so nothing is imported until a command runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from transgrasp import __version__
from transgrasp.core.errors import TransGraspError


def build_parser() -> argparse.ArgumentParser:
    import transgrasp.commands as commands

    parser = argparse.ArgumentParser(
        prog="transgrasp",
        description="Safe grasps of transparent labware from one RGB-D frame (TransGraspNet).",
    )
    parser.add_argument("--version", action="version", version=f"transgrasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"transgrasp.commands.{info.name}")
        module.register(sub)
    return parser


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (multi-line messages, e.g. YAML parser errors, are joined)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; exit codes: 0 done (a refusal included), 2 bad input or usage, 1 a bug, 130 interrupted.

    User errors are raised as :class:`~transgrasp.core.errors.TransGraspError` where the input
    enters and print one line that names the fix. Anything else is a bug: one line that says so
    (``TRANSGRASP_TRACEBACK=1`` re-raises it with the traceback).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    stage = getattr(args, f"{args.command}_command", None)
    name = f"transgrasp {args.command}" + (f" {stage}" if stage else "")
    try:
        return int(args.func(args) or 0)
    except TransGraspError as exc:
        print(f"{name}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # last resort: not a user error (those are TransGraspError), so say it is a bug
        if os.environ.get("TRANSGRASP_TRACEBACK"):
            raise
        kind = "internal error"
        if isinstance(exc, OSError):  # e.g. a disk that filled up mid-run
            kind = "operating-system error (check paths, permissions and free disk space)"
        print(
            f"{name}: {kind}: {type(exc).__name__}: {one_line(exc)} -- if the input is right this is a bug; "
            "please report it with the command line (TRANSGRASP_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
