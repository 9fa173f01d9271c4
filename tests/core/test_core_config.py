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


def test_layered_configs_merge_in_order_then_overrides(tmp_path):
    from transgrasp.core.config import load_layered

    (tmp_path / "a.yaml").write_text("name: a\nsteps: 5\noptim: {lr: 0.1, kind: adamw}\n")
    (tmp_path / "b.yaml").write_text("steps: 7\noptim: {lr: 0.01}\n")
    cfg = load_layered(Run, [tmp_path / "a.yaml", tmp_path / "b.yaml"], ["optim.lr=0.5"])
    # b overrides a key by key (optim.kind survives), the override wins last, untouched keys keep defaults
    assert (cfg.name, cfg.steps, cfg.optim.kind, cfg.optim.lr, cfg.size) == ("a", 7, "adamw", 0.5, (320, 240))
    (tmp_path / "bad.yaml").write_text("optim: {lrr: 1}\n")
    with pytest.raises(InputError, match="lrr"):
        load_layered(Run, [tmp_path / "a.yaml", tmp_path / "bad.yaml"])
