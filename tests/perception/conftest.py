"""Perception tests: one thread, fixed torch seed, tiny configs and datasets."""

from __future__ import annotations

import pytest
from det_toys import ellipse_sample, tiny_config

from transgrasp.datasets.sample import Sample
from transgrasp.perception.config import DetModelConfig


@pytest.fixture(autouse=True)
def _one_thread():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def tiny_cfg() -> DetModelConfig:
    return tiny_config()


@pytest.fixture
def tiny_dataset() -> list[Sample]:
    return [ellipse_sample(i) for i in range(8)]
