"""``transgrasp`` command line: a thin layer over the library.

Each module in :mod:`transgrasp.commands` adds one sub-command (or a group) by
defining ``register(subparsers)``; the parser is assembled from them at call
time, so nothing is imported until a command runs.
"""

from __future__ import annotations

import argparse
import importlib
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except TransGraspError as exc:
        print(f"transgrasp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
