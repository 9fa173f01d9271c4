"""`transgrasp train ...`: a group whose sub-commands are this package's modules.

Each module defines ``register(subparsers)`` and adds one ``transgrasp train <name>`` command.
"""

from __future__ import annotations

from typing import Any

from transgrasp.commands._group import register_group


def register(sub: Any) -> None:
    register_group(sub, "train", "train a network (det, depth) with the shared loop", __name__, __path__)
