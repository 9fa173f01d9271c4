"""Typed configuration of the shared training loop (optimiser, LR schedule, loop settings).

The task-specific parts (network, data) have their own config sections in the
task's room; a run's YAML holds both, e.g. ``model:`` / ``data:`` from the task
and ``train:`` from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["OptimConfig", "ScheduleConfig", "TrainConfig"]


@dataclass
class OptimConfig:
    """Optimiser settings."""

    name: Literal["sgd", "adamw"] = "sgd"
    """``sgd`` (momentum, as Mask R-CNN) or ``adamw`` (as TDCNet fine-tuning)."""
    lr: float = 0.002
    """Peak learning rate (after warm-up). The paper: 0.002 pre-training, 0.0002 fine-tuning."""
    momentum: float = 0.9
    """SGD momentum (ignored by AdamW)."""
    betas: tuple[float, float] = (0.9, 0.999)
    """AdamW betas (ignored by SGD)."""
    weight_decay: float = 1e-4
    """Decoupled (AdamW) or L2 (SGD) weight decay."""


@dataclass
class ScheduleConfig:
    """Learning-rate schedule: linear warm-up, then cosine, step or constant."""

    name: Literal["cosine", "step", "constant"] = "cosine"
    """Shape after warm-up."""
    warmup_steps: int = 100
    """Steps of linear warm-up from ``warmup_factor * lr`` to ``lr`` (0 = none)."""
    warmup_factor: float = 0.001
    """LR multiplier at step 0 of the warm-up."""
    milestones: tuple[float, ...] = (0.67, 0.89)
    """``step``: fractions of the total steps at which the LR is multiplied by ``gamma``."""
    gamma: float = 0.1
    """``step``: LR multiplier at each milestone."""
    min_lr_factor: float = 0.0
    """``cosine``: final LR as a fraction of the peak."""


@dataclass
class TrainConfig:
    """Loop settings shared by every task."""

    epochs: int = 20
    """Passes over the training set (the paper: 20 pre-training, 10 fine-tuning)."""
    max_steps: int = 0
    """If > 0, stop after this many optimiser steps instead (the schedule spans these steps)."""
    batch_size: int = 2
    """Samples per optimiser step per process."""
    num_workers: int = 0
    """DataLoader worker processes (0 = load in the main process)."""
    grad_clip_norm: float = 10.0
    """Clip the global gradient L2 norm to this value (0 = no clipping)."""
    amp: bool = True
    """Mixed precision (float16 autocast + GradScaler); only ever used on CUDA, ignored on CPU."""
    seed: int = 0
    """Seeds weights, data order and augmentation; the same seed reproduces a run."""
    device: str = "auto"
    """``auto`` (CUDA if available, else CPU), ``cpu``, ``cuda`` or ``cuda:N``."""
    eval_every_steps: int = 0
    """Run the task's evaluation every K steps (0 = at the end of each epoch only)."""
    checkpoint_every_steps: int = 200
    """Write a checkpoint every K steps (and always at the end and on a time-budget stop)."""
    keep_checkpoints: int = 3
    """How many step checkpoints to keep (older ones are deleted; the final model is always kept)."""
    log_every_steps: int = 10
    """Append averaged losses to ``metrics.jsonl`` every K steps."""
    max_minutes: float = 0.0
    """If > 0, save a checkpoint and stop after this much wall time; ``--resume`` continues."""
    optim: OptimConfig = field(default_factory=OptimConfig)
    """Optimiser."""
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    """Learning-rate schedule."""
