"""A command group (``transgrasp eval ...``, ``transgrasp train ...``) whose sub-commands are a package's modules."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from collections.abc import Iterable
from typing import Any


def register_group(sub: Any, name: str, help_text: str, package: str, path: Iterable[str]) -> None:
    """Add ``transgrasp <name> <stage>``: each non-private module of ``package`` registers one stage."""
    parser = sub.add_parser(name, help=help_text)
    group = parser.add_subparsers(dest=f"{name}_command", metavar="STAGE")
    for info in sorted(pkgutil.iter_modules(list(path)), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{package}.{info.name}").register(group)

    def missing(args: argparse.Namespace) -> int:
        parser.print_help()
        return 2

    parser.set_defaults(func=missing)
