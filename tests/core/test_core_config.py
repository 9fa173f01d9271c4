from dataclasses import dataclass, field
from typing import Literal

import pytest

from transgrasp.core import InputError
from transgrasp.core.config import apply_overrides, from_dict, load_yaml, save_yaml, to_dict


@dataclass
class Optim:
    lr: float = 0.002
    """learning rate"""
    kind: Literal["sgd", "adamw"] = "sgd"
    """optimiser"""


@dataclass
class Run:
    name: str = "x"
    """run name"""
    steps: int = 10
    """steps"""
    size: tuple[int, int] = (320, 240)
    """input size"""
    optim: Optim = field(default_factory=Optim)
    """optimiser settings"""


def test_round_trip_yaml(tmp_path):
    cfg = Run(name="a", optim=Optim(lr=0.1, kind="adamw"))
    save_yaml(cfg, tmp_path / "c.yaml")
    assert load_yaml(Run, tmp_path / "c.yaml") == cfg
    assert to_dict(cfg)["size"] == [320, 240]


def test_unknown_keys_and_types_are_named():
    with pytest.raises(InputError, match=r"unknown key\(s\) \['lrr'\]"):
        from_dict(Run, {"optim": {"lrr": 1}})
    with pytest.raises(InputError, match="expected an integer"):
        from_dict(Run, {"steps": "ten"})
    with pytest.raises(InputError, match="not one of"):
        from_dict(Run, {"optim": {"kind": "adam"}})


def test_overrides():
    cfg = apply_overrides(Run(), ["optim.lr=0.5", "steps=3"])
    assert cfg.optim.lr == 0.5 and cfg.steps == 3
    with pytest.raises(InputError, match="no key"):
        apply_overrides(Run(), ["optim.mom=1"])
