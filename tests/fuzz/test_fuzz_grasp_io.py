"""Fuzzing ``GraspGroup`` I/O: arrays of any shape, dtype and value; saved files flipped, cut or random.

A group is built and survives ``save_npy`` / ``from_npy`` unchanged, or an InputError says why not
(1,000 cases per property).
"""

from __future__ import annotations

import numpy as np
import pytest
from fuzz_cases import FUZZ, MUTATIONS, mutate, write
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from transgrasp.core import InputError
from transgrasp.core.grasp import GRASP_ARRAY_LEN, GraspGroup

SHAPES = st.one_of(
    st.tuples(st.integers(0, 6), st.just(GRASP_ARRAY_LEN)),
    st.just((GRASP_ARRAY_LEN,)),
    hnp.array_shapes(min_dims=0, max_dims=3, max_side=20),
)
ARRAYS = st.one_of(
    hnp.arrays(st.sampled_from([np.float64, np.float32, np.float16]), SHAPES),
    hnp.arrays(st.sampled_from([np.int64, np.uint8, np.bool_]), SHAPES),
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("grasps")


@FUZZ
@given(array=ARRAYS)
def test_group_from_arrays_round_trips(array, folder):
    try:
        group = GraspGroup(array)
    except InputError:
        return
    assert group.array.shape[1:] == (GRASP_ARRAY_LEN,) and np.all(np.isfinite(group.array))
    path = folder / "round_trip.npy"
    group.save_npy(path)
    back = GraspGroup.from_npy(path)
    np.testing.assert_array_equal(back.array, group.array)
    assert back.frame == group.frame


@pytest.fixture(scope="module")
def saved(folder) -> bytes:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )
    group = GraspGroup.from_poses(R, rng.normal(size=(5, 3)), widths_m=np.full(5, 0.05), scores=rng.random(5))
    group.save_npy(folder / "valid.npy")
    return (folder / "valid.npy").read_bytes()


@FUZZ
@given(mutation=MUTATIONS, garbage=st.none() | st.binary(max_size=512))
def test_from_npy_on_corrupt_files(mutation, garbage, saved, folder):
    path = write(folder, "corrupt.npy", garbage if garbage is not None else mutate(saved, mutation))
    try:
        group = GraspGroup.from_npy(path)
    except InputError:
        return
    assert group.array.ndim == 2 and group.array.shape[1] == GRASP_ARRAY_LEN
    assert np.all(np.isfinite(group.array))
