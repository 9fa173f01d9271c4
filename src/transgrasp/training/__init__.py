"""One training loop for every network (detector, depth completion).

A network plugs in as a :class:`Task`; :func:`fit` trains it from a :class:`TrainConfig`.
Weight files are read and written by :mod:`transgrasp.checkpoint`.
"""

from __future__ import annotations

from transgrasp.checkpoint import latest_checkpoint, load_weights, read_weights, save_weights
from transgrasp.training.config import OptimConfig, ScheduleConfig, TrainConfig
from transgrasp.training.loop import FitResult, MapDataset, Task, epoch_batches, fit, move_to_device
from transgrasp.training.schedule import lr_factor

__all__ = [
    "FitResult",
    "MapDataset",
    "OptimConfig",
    "ScheduleConfig",
    "Task",
    "TrainConfig",
    "epoch_batches",
    "fit",
    "latest_checkpoint",
    "load_weights",
    "lr_factor",
    "move_to_device",
    "read_weights",
    "save_weights",
]
