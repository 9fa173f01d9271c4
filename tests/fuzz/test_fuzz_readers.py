"""Fuzzing the readers where files enter: images, depth, intrinsics, transforms, instance ids.

Random bytes under each suffix, and valid tiny files with flipped or truncated bytes: every
reader either returns a valid value or raises InputError (1,000 cases per property).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from fuzz_cases import FUZZ, MUTATIONS, mutate, write
from hypothesis import given
from hypothesis import strategies as st
from scipy.io import savemat

from transgrasp.core import CameraIntrinsics, InputError
from transgrasp.core import io as tio
from transgrasp.core.instances import Instances
from transgrasp.core.transform import RigidTransform
from transgrasp.frame_io import instances_from_id_image, load_intrinsics_for, load_transform

H, W = 24, 32
K = np.array([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def quiet_cv2():
    cv = tio.cv2()
    level = cv.utils.logging.getLogLevel()
    cv.utils.logging.setLogLevel(cv.utils.logging.LOG_LEVEL_SILENT)  # corrupt files make OpenCV log every read
    yield
    cv.utils.logging.setLogLevel(level)


@pytest.fixture(scope="module")
def valid(tmp_path_factory, quiet_cv2) -> dict[str, bytes]:
    """Bytes of one valid tiny file per format, keyed by file name."""
    d = tmp_path_factory.mktemp("valid")
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (H, W, 3), np.uint8)
    depth = np.full((H, W), 0.7, np.float32)
    depth[:4] = 0.0
    ids = np.zeros((H, W), np.uint16)
    ids[5:15, 5:15], ids[2:6, 20:30] = 1, 2
    tio.write_rgb(d / "rgb.png", rgb)
    tio.write_rgb(d / "rgb.jpg", rgb)
    tio.write_depth_png(d / "depth.png", depth)
    tio.write_depth_exr(d / "depth.exr", depth)
    np.save(d / "depth.npy", depth)
    np.save(d / "depth_mm.npy", np.round(depth * 1000).astype(np.uint16))
    tio.cv2().imwrite(str(d / "ids.png"), ids)
    cam = {"fx": 30.0, "fy": 30.0, "cx": 15.5, "cy": 11.5, "width": W, "height": H}
    (d / "cam.yaml").write_text(yaml.safe_dump(cam))
    (d / "cam.json").write_text(json.dumps({"K": K.tolist(), "width": W, "height": H}))
    np.save(d / "cam.npy", K)
    savemat(d / "meta.mat", {"intrinsic_matrix": K, "factor_depth": np.array([[1000.0]])})
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.5]
    np.savetxt(d / "T.txt", T)
    (d / "T.json").write_text(json.dumps({"matrix": T.tolist()}))
    np.save(d / "T.npy", T)
    return {p.name: p.read_bytes() for p in d.iterdir()}


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _check_rgb(path) -> None:
    try:
        rgb = tio.read_rgb(path)
    except InputError:
        return
    assert rgb.dtype == np.uint8 and rgb.ndim == 3 and rgb.shape[2] == 3


def _check_depth(path, kwargs) -> None:
    try:
        depth = tio.read_depth(path, **kwargs)
    except InputError:
        return
    assert depth.dtype == np.float32 and depth.ndim == 2
    assert np.all(np.isfinite(depth)) and np.all(depth >= 0)


def _check_ids(path) -> None:
    try:
        inst = instances_from_id_image(path, (H, W))
    except InputError:
        return
    assert isinstance(inst, Instances) and len(inst) >= 1


def _check_intrinsics(path) -> None:
    try:
        intr, _ = load_intrinsics_for(path, W, H)
    except InputError:
        return
    assert isinstance(intr, CameraIntrinsics) and intr.shape == (H, W)


def _check_transform(path) -> None:
    try:
        T = load_transform(path)
    except InputError:
        return
    assert isinstance(T, RigidTransform) and np.all(np.isfinite(T.matrix))


def _check_factor_depth(path) -> None:
    try:
        factor = tio.read_graspnet_factor_depth(path)
    except InputError:
        return
    assert np.isfinite(factor) and factor > 0


DEPTH_KWARGS = st.fixed_dictionaries(
    {"nonfinite": st.sampled_from(["raise", "zero"])},
    optional={
        "depth_unit": st.sampled_from(["mm", "cm", "m"]),
        "depth_scale": st.floats(allow_nan=True, allow_infinity=True),
        "integer_scale": st.floats(min_value=1.0, max_value=1e5),
    },
)
READERS = {  # reader -> (suffixes it is handed, valid files to mutate)
    "rgb": ((".png", ".jpg"), ("rgb.png", "rgb.jpg")),
    "depth": ((".png", ".exr", ".npy", ".tif"), ("depth.png", "depth.exr", "depth.npy", "depth_mm.npy")),
    "ids": ((".png",), ("ids.png",)),
    "intrinsics": ((".yaml", ".json", ".npy", ".mat"), ("cam.yaml", "cam.json", "cam.npy", "meta.mat")),
    "transform": ((".txt", ".json", ".npy"), ("T.txt", "T.json", "T.npy")),
    "factor_depth": ((".mat",), ("meta.mat",)),
}


def _read(reader: str, path, depth_kwargs) -> None:
    if reader == "rgb":
        _check_rgb(path)
    elif reader == "depth":
        _check_depth(path, depth_kwargs)
    elif reader == "ids":
        _check_ids(path)
    elif reader == "intrinsics":
        _check_intrinsics(path)
    elif reader == "transform":
        _check_transform(path)
    else:
        _check_factor_depth(path)


@pytest.mark.parametrize("reader", list(READERS))
def test_readers_on_random_bytes(reader, work, quiet_cv2):
    suffixes = READERS[reader][0]

    @FUZZ
    @given(data=st.binary(max_size=512), suffix=st.sampled_from(suffixes), depth_kwargs=DEPTH_KWARGS)
    def prop(data, suffix, depth_kwargs):
        _read(reader, write(work, f"random{suffix}", data), depth_kwargs)

    prop()


@pytest.mark.parametrize("reader", list(READERS))
def test_readers_on_mutated_files(reader, work, valid):
    names = READERS[reader][1]

    @FUZZ
    @given(name=st.sampled_from(names), mutation=MUTATIONS, depth_kwargs=DEPTH_KWARGS)
    def prop(name, mutation, depth_kwargs):
        _read(reader, write(work, f"mutated_{name}", mutate(valid[name], mutation)), depth_kwargs)

    prop()


SIZE_KEYS = ("width", "height", "image_width", "h", "w")
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False, width=32), max_size=10),
    st.lists(st.lists(st.integers(-5, 50), max_size=4), max_size=4),
)


@FUZZ
@given(
    mapping=st.dictionaries(
        st.sampled_from(["fx", "fy", "cx", "cy", "K", "intrinsic_matrix", "camera_matrix", *SIZE_KEYS]), VALUES
    ),
    suffix=st.sampled_from([".yaml", ".json"]),
)
def test_intrinsics_from_random_mappings(mapping, suffix, work):
    """Structured garbage: the right keys with values of any type and size."""
    text = yaml.safe_dump(mapping) if suffix == ".yaml" else json.dumps(mapping)
    _check_intrinsics(write(work, f"mapping{suffix}", text.encode()))


@FUZZ
@given(
    array=st.one_of(
        st.builds(np.asarray, st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=20)),
        st.builds(
            lambda v, shape: np.full(shape, v),
            st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(2**31), 2**31),
            st.sampled_from([(3, 3), (4, 4), (H, W), (H, W, 1), (H, W, 3), (0,), (1, 1), (2, H, W)]),
        ),
    ),
    dtype=st.sampled_from(["float32", "float64", "uint16", "int32", "int64", "uint8", "bool", "float16"]),
    target=st.sampled_from(["depth", "intrinsics", "transform"]),
)
def test_npy_readers_on_random_arrays(array, dtype, target, work):
    """Valid .npy files of every shape, dtype and value (NaN, inf, negative, huge)."""
    with np.errstate(invalid="ignore", over="ignore"):
        arr = array.astype(dtype)
    path = work / f"array_{target}.npy"
    np.save(path, arr)
    if target == "depth":
        _check_depth(path, {})
        _check_depth(path, {"nonfinite": "zero", "depth_unit": "mm"})
    elif target == "intrinsics":
        _check_intrinsics(path)
    else:
        _check_transform(path)
