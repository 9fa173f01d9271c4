"""`transgrasp eval ...`: a group whose sub-commands are this package's modules.

Each module defines ``register(subparsers)`` and adds one ``transgrasp eval <name>`` command.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from typing import Any


def register(sub: Any) -> None:
    parser = sub.add_parser("eval", help="evaluate a stage (det, depth, grasp) on a dataset")
    group = parser.add_subparsers(dest="eval_command", metavar="STAGE")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}").register(group)
    parser.set_defaults(func=lambda args: _missing(parser, args))


def _missing(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    parser.print_help()
    return 2
