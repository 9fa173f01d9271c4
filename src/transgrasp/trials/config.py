"""Settings of a twin campaign: the twin and its criteria, the image size, the grasp stage's budget."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from transgrasp.sim.trial import TrialConfig

__all__ = ["DEPTHS", "MASKS", "SCENARIOS", "STRATEGIES", "CampaignConfig"]

STRATEGIES = ("raw", "refined")
DEPTHS = ("gt", "raw", "completed")
SCENARIOS = ("single", "clutter")
MASKS = ("given", "network")


@dataclass
class CampaignConfig:
    trial: TrialConfig = field(default_factory=TrialConfig)
    """Twin, planner and success criteria."""
    width: int = 640
    """Depth image width (px); D435-like intrinsics are scaled to it."""
    height: int = 480
    """Depth image height (px)."""
    min_cloud_points: int = 50
    """Fewer valid depth points on the target than this is a perception failure."""
    max_scene_points: int = 20000
    """Scene points kept (random subset) for gripper collision checks."""
    n_seeds: int = 512
    """Antipodal sampler seeds per object (grasp's default)."""
    max_scene_tries: int = 5
    """Seeds tried per requested trial when a scene has no stable upright vessel to pick (scene rejected)."""
    completion_weights: str | None = None
    """Depth-completion weights for ``--depth completed`` (None = the shipped model)."""
    object_model: Literal["revolution", "off"] = "revolution"
    """The pipeline's one-view object models: 'revolution' (its default) or 'off' (the per-pixel cloud only)."""
    masks: Literal["given", "network"] = "given"
    """The instance masks the pipeline starts from: 'given' (the scene's true masks, every object's: the twin tests
    the grasp stage alone) or 'network' (the shipped detector on the rendered RGB with the consistency stage, as
    ``transgrasp grasp`` runs: the trial's target must be among the kept detections at mask IoU >= 0.5, else the
    trial fails at perception)."""
    render_rgb: bool = False
    """Path-trace the RGB even when nothing needs it (``--masks network`` and ``--depth completed`` always do). The
    sensor model measures the rendered texture, so its raw depth then differs from a flat-textured scene's: set it
    for given-mask trials that are to be compared with ``--masks network`` on the same scenes."""

    def renders_rgb(self, depth: str) -> bool:
        """Whether a trial's scene is path-traced: the completion network and the detector look at its RGB."""
        return depth == "completed" or self.masks == "network" or self.render_rgb
