"""The weight and trainer-state files of a run now live in the leaf :mod:`transgrasp.checkpoint`.

This name stays only for :mod:`transgrasp.training.loop`, which imports it (its import line moves with the
campaign/trials work); new code imports :mod:`transgrasp.checkpoint`.
"""

from __future__ import annotations

from transgrasp.checkpoint import (
    CONFIG_NAME,
    STATE_NAME,
    WEIGHTS_NAME,
    checkpoint_dirs,
    describe_mismatch,
    latest_checkpoint,
    load_state,
    load_weights,
    read_weights,
    resolve_weights_path,
    save_state,
    save_weights,
)

__all__ = [
    "CONFIG_NAME",
    "STATE_NAME",
    "WEIGHTS_NAME",
    "checkpoint_dirs",
    "describe_mismatch",
    "latest_checkpoint",
    "load_state",
    "load_weights",
    "read_weights",
    "resolve_weights_path",
    "save_state",
    "save_weights",
]
