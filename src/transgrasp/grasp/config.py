"""The grasp stage's config tree (``configs/grasp_*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from transgrasp.core.config import load_yaml
from transgrasp.grasp.gripper import GripperConfig
from transgrasp.grasp.refine import RefineConfig
from transgrasp.grasp.sampler import SamplerConfig

__all__ = ["GraspConfig", "load_grasp_config"]


@dataclass
class GraspConfig:
    """Gripper, sampler and refiner settings. The top-level ``gripper`` is the one used by both
    stages (it replaces ``sampler.gripper`` and ``refine.gripper``)."""

    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The parallel-jaw gripper."""
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    """Antipodal candidate sampler."""
    refine: RefineConfig = field(default_factory=RefineConfig)
    """Scores, weights and safety gates."""

    def __post_init__(self) -> None:
        self.sampler.gripper = self.gripper
        self.refine.gripper = self.gripper


def load_grasp_config(path: str | Path | None = None) -> GraspConfig:
    """Defaults when ``path`` is None, else the YAML file (unknown keys are rejected)."""
    if path is None:
        return GraspConfig()
    return load_yaml(GraspConfig, path)
