"""Fuzzing the config boundary: ``--set key=value`` overrides and config YAML files.

Real dotted keys (and near misses) with values of every YAML type, and mutated config files:
the result is a config of the right type or an InputError (1,000 cases per property).
"""

from __future__ import annotations

import dataclasses

import pytest
import yaml
from fuzz_cases import FUZZ, MUTATIONS, mutate, write
from hypothesis import given
from hypothesis import strategies as st

from transgrasp.core import InputError
from transgrasp.core.config import apply_overrides, from_dict, load_yaml, to_dict
from transgrasp.execution.config import ExecutionConfig
from transgrasp.pipeline import PipelineConfig
from transgrasp.synth.config import SynthConfig

CONFIGS = (PipelineConfig, ExecutionConfig, SynthConfig)


def _keys(tree: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in tree.items():
        out.append(prefix + k)
        if isinstance(v, dict):
            out += _keys(v, prefix + k + ".")
    return out


KEYS = {cls: _keys(to_dict(cls())) for cls in CONFIGS}
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
#: what a user types after "=": YAML of any type, and raw text that may not be YAML at all
VALUES = st.one_of(
    SCALARS.map(lambda v: yaml.safe_dump(v).removesuffix("\n...\n").strip()),
    st.lists(SCALARS, max_size=4).map(lambda v: yaml.safe_dump(v, default_flow_style=True).strip()),
    st.dictionaries(st.text(max_size=6), SCALARS, max_size=3).map(lambda v: yaml.safe_dump(v, default_flow_style=True)),
    st.text(max_size=20),
    st.sampled_from(["[1,", "{a: ", ".nan", "-.inf", "1e400", "0x1F", "~", "'", "!!python/object:os.system", "&a *a"]),
)


def _override(cls: type) -> st.SearchStrategy[str]:
    key = st.one_of(
        st.sampled_from(KEYS[cls]),
        st.sampled_from(KEYS[cls]).map(lambda k: k + ".x"),
        st.sampled_from(KEYS[cls]).map(lambda k: k.upper()),
        st.text(max_size=15),
    )
    with_value = st.builds(lambda k, v: f"{k}={v}", key, VALUES)
    return st.one_of(with_value, st.text(max_size=15))


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_set_overrides(cls):
    @FUZZ
    @given(overrides=st.lists(_override(cls), min_size=1, max_size=3))
    def prop(overrides):
        try:
            cfg = apply_overrides(cls(), overrides)
        except InputError:
            return
        assert isinstance(cfg, cls)
        assert from_dict(cls, to_dict(cfg)) == cfg  # an accepted config survives the save/load round trip

    prop()


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("configs")
    return {cls: yaml.safe_dump(to_dict(cls()), sort_keys=False).encode() for cls in CONFIGS}, d


@FUZZ
@given(cls=st.sampled_from(CONFIGS), mutation=MUTATIONS, garbage=st.none() | st.binary(max_size=256))
def test_config_files(cls, mutation, garbage, saved):
    """A saved config with flipped or truncated bytes, or random bytes: a config or an InputError."""
    texts, folder = saved
    path = write(folder, "config.yaml", garbage if garbage is not None else mutate(texts[cls], mutation))
    try:
        cfg = load_yaml(cls, path)
    except InputError:
        return
    assert isinstance(cfg, cls) and dataclasses.is_dataclass(cfg)
