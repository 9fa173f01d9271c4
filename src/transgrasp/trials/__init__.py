"""Twin campaigns: the user's :class:`~transgrasp.pipeline.Pipeline` on generated scenes, executed in the twin.

This room sits above :mod:`transgrasp.pipeline`: it draws scenes with :mod:`transgrasp.synth`, computes grasps
with the pipeline and carries them out and judges them with :mod:`transgrasp.sim` (which imports neither).

- :mod:`~transgrasp.trials.config`: :class:`CampaignConfig` (twin, criteria, image size, grasp budget).
- :mod:`~transgrasp.trials.scenes`: a generated scene paired with its twin bodies.
- :mod:`~transgrasp.trials.grasping`: the pipeline's candidates, a strategy's pick, its run in the twin.
- :mod:`~transgrasp.trials.campaign`: batches of trials, sharded, and the success-rate table.
- :mod:`~transgrasp.trials.labels`: calibration labels (several executed candidates per scene).
- :mod:`~transgrasp.trials.liquid`: the paper's liquid transport test.
"""

from transgrasp.trials.campaign import SceneTrial, run_campaign, scene_trial, summarise
from transgrasp.trials.config import DEPTHS, SCENARIOS, STRATEGIES, CampaignConfig
from transgrasp.trials.labels import label_candidates
from transgrasp.trials.liquid import LIQUID_VESSELS, LiquidTrial, liquid_trial
from transgrasp.trials.scenes import SceneRejectedError, generate_scene

__all__ = [
    "DEPTHS",
    "LIQUID_VESSELS",
    "SCENARIOS",
    "STRATEGIES",
    "CampaignConfig",
    "LiquidTrial",
    "SceneRejectedError",
    "SceneTrial",
    "generate_scene",
    "label_candidates",
    "liquid_trial",
    "run_campaign",
    "scene_trial",
    "summarise",
]
