"""Synthetic transparent-labware scenes: composer, Mitsuba renderer, D435-like sensor, dataset runs.

Main entry points:

- :func:`transgrasp.synth.generate.generate_sample` — one sample from ``(seed, index)``.
- :func:`transgrasp.synth.runner.run_synth` — a resumable, shardable dataset run (``transgrasp synth``).
- :func:`transgrasp.synth.sensor.simulate_d435_depth` and :func:`~transgrasp.synth.sensor.depth_error_statistics`.
- :func:`transgrasp.synth.study.sensor_study` — the sensor statistics over generated scenes.
- :func:`transgrasp.synth.montage.montage` — the picture ``transgrasp show`` writes.

Nothing is imported at package import time beyond these names' modules being lazily loaded.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "SynthConfig",
    "depth_error_statistics",
    "generate_sample",
    "montage",
    "run_synth",
    "sensor_study",
    "simulate_d435_depth",
]

_WHERE = {
    "SynthConfig": "transgrasp.synth.config",
    "generate_sample": "transgrasp.synth.generate",
    "run_synth": "transgrasp.synth.runner",
    "sensor_study": "transgrasp.synth.study",
    "simulate_d435_depth": "transgrasp.synth.sensor",
    "depth_error_statistics": "transgrasp.synth.sensor",
    "montage": "transgrasp.synth.montage",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'transgrasp.synth' has no attribute {name!r}")
