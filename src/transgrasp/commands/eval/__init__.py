"""`transgrasp eval ...`: a group whose sub-commands are this package's modules.

Each module defines ``register(subparsers)`` and adds one ``transgrasp eval <name>`` command.
"""

from __future__ import annotations

from typing import Any

from transgrasp.commands._group import register_group


def register(sub: Any) -> None:
    register_group(sub, "eval", "evaluate a stage (det, depth, grasp) on a dataset", __name__, __path__)
