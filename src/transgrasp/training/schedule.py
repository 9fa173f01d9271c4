"""Learning-rate schedule as a pure function of the step (so resuming needs no scheduler state)."""

from __future__ import annotations

import math

from transgrasp.training.config import ScheduleConfig

__all__ = ["lr_factor"]


def lr_factor(step: int, total_steps: int, cfg: ScheduleConfig) -> float:
    """Multiplier of the peak learning rate at optimiser step ``step`` (0-based) of ``total_steps``.

    Linear warm-up from ``cfg.warmup_factor`` to 1 over ``cfg.warmup_steps``; then
    ``cosine``: ``min + (1 - min) * (1 + cos(pi * t)) / 2`` with ``t`` the progress after warm-up in [0, 1];
    ``step``: ``gamma ** k`` with ``k`` the number of milestones (fractions of ``total_steps``) passed;
    ``constant``: 1.

    >>> from transgrasp.training.config import ScheduleConfig
    >>> lr_factor(0, 100, ScheduleConfig(name="constant", warmup_steps=0))
    1.0
    """
    total_steps = max(int(total_steps), 1)
    if cfg.warmup_steps > 0 and step < cfg.warmup_steps:
        alpha = step / cfg.warmup_steps
        return cfg.warmup_factor * (1.0 - alpha) + alpha
    if cfg.name == "constant":
        return 1.0
    if cfg.name == "step":
        passed = sum(1 for m in cfg.milestones if step >= m * total_steps)
        return float(cfg.gamma**passed)
    span = max(total_steps - cfg.warmup_steps, 1)
    t = min(max((step - cfg.warmup_steps) / span, 0.0), 1.0)
    return cfg.min_lr_factor + (1.0 - cfg.min_lr_factor) * 0.5 * (1.0 + math.cos(math.pi * t))
