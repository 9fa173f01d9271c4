"""``core.io`` depth units and scales: every unit path of ``read_depth`` and the uint16 boundaries (mutation tests).

Values are chosen so each unit gives a different, hand-computed number of metres.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import savemat

from transgrasp.core import InputError
from transgrasp.core import io as tio

RAW = np.array([[0, 750], [1000, 2000]], np.uint16)


# ------------------------------------------------------------------ uint16 <-> metres
def test_depth_to_uint16_rounds_and_keeps_zero() -> None:
    d = np.array([[0.0, 0.0004], [0.0005001, 1.2345]], np.float32)
    out = tio.depth_to_uint16(d)
    assert out.dtype == np.uint16
    assert out.tolist() == [[0, 0], [1, 1235]]  # round(d * 1000): 0.4 -> 0, 0.5001 -> 1, 1234.50005 (f32) -> 1235
    assert tio.depth_to_uint16(np.array([[0.25]], np.float32), depth_scale=4000.0).tolist() == [[1000]]


def test_depth_to_uint16_limit_is_65535_units() -> None:
    assert tio.depth_to_uint16(np.array([[6.5535]], np.float32), depth_scale=10000.0).tolist() == [[65535]]
    with pytest.raises(InputError, match=r"depth up to 6\.554 m does not fit uint16 at depth_scale=10000\.0; "
                                         r"use depth_scale <= 10000"):
        tio.depth_to_uint16(np.array([[6.5536]], np.float32), depth_scale=10000.0)
    assert tio.depth_to_uint16(np.zeros((0, 0), np.float32)).shape == (0, 0)


@pytest.mark.parametrize("scale", [0.0, -1000.0, float("nan"), float("inf")])
def test_depth_scale_must_be_a_positive_number(scale: float) -> None:
    with pytest.raises(InputError, match="depth_scale must be a positive number of depth units per metre"):
        tio.depth_to_uint16(np.ones((1, 1), np.float32), depth_scale=scale)
    with pytest.raises(InputError, match="depth_scale must be a positive number of depth units per metre"):
        tio.depth_from_uint16(RAW, depth_scale=scale)


@pytest.mark.parametrize("dtype", [np.uint16, np.uint8, np.int16, np.int32, np.uint32, np.int64])
def test_depth_from_integer_images(dtype) -> None:
    raw = np.array([[0, 75], [100, 120]], dtype)
    out = tio.depth_from_uint16(raw, depth_scale=100.0)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, [[0.0, 0.75], [1.0, 1.2]], rtol=1e-7)
    np.testing.assert_allclose(tio.depth_from_uint16(np.array([[1500]], np.uint16)), [[1.5]])  # default mm


@pytest.mark.parametrize("dtype", [np.float32, np.float64, bool])
def test_depth_from_uint16_rejects_non_integer_images(dtype) -> None:
    with pytest.raises(InputError, match="raw depth must be an integer image, got"):
        tio.depth_from_uint16(np.zeros((2, 2), dtype))


def test_png_round_trip_at_other_scales(tmp_path) -> None:
    d = np.array([[0.0, 0.25], [1.5, 2.0]], np.float32)
    tio.write_depth_png(tmp_path / "d.png", d, depth_scale=4000.0)
    raw = tio.cv2().imread(str(tmp_path / "d.png"), tio.cv2().IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.tolist() == [[0, 1000], [6000, 8000]]
    np.testing.assert_allclose(tio.read_depth_png(tmp_path / "d.png", depth_scale=4000.0), d)
    np.testing.assert_allclose(tio.read_depth_png(tmp_path / "d.png"), raw / 1000.0)


def test_read_depth_png_rejects_8_bit_and_colour(tmp_path) -> None:
    tio.cv2().imwrite(str(tmp_path / "g8.png"), np.zeros((2, 2), np.uint8))
    with pytest.raises(InputError, match=r"a depth PNG must be single-channel 16-bit, got uint8 with shape \(2, 2\)"):
        tio.read_depth_png(tmp_path / "g8.png")
    tio.cv2().imwrite(str(tmp_path / "c16.png"), np.zeros((2, 2, 3), np.uint16))
    with pytest.raises(InputError, match=r"single-channel 16-bit, got uint16 with shape \(2, 2, 3\)"):
        tio.read_depth_png(tmp_path / "c16.png")
    with pytest.raises(InputError, match="depth file not found"):
        tio.read_depth_png(tmp_path / "none.png")


# ------------------------------------------------------------------ read_depth: every unit path
@pytest.fixture
def raw_png(tmp_path):
    p = tmp_path / "raw.png"
    tio.cv2().imwrite(str(p), RAW)
    return p


@pytest.mark.parametrize(
    ("kwargs", "per_m"),
    [({}, 1000.0), ({"depth_unit": "mm"}, 1000.0), ({"depth_unit": "cm"}, 100.0), ({"depth_unit": "m"}, 1.0),
     ({"depth_scale": 4000.0}, 4000.0), ({"depth_scale": 1000.0}, 1000.0), ({"integer_scale": 2000.0}, 2000.0),
     ({"integer_scale": 2000.0, "depth_scale": 4000.0}, 4000.0),
     ({"integer_scale": 2000.0, "depth_unit": "cm"}, 100.0)],
)
@pytest.mark.parametrize("suffix", [".png", ".npy"])
def test_integer_depth_units(tmp_path, kwargs, per_m: float, suffix: str) -> None:
    raw = RAW if per_m >= 100 else np.array([[0, 1], [2, 0]], np.uint16)  # metres must stay plausible
    p = tmp_path / f"raw{suffix}"
    if suffix == ".png":
        tio.cv2().imwrite(str(p), raw)
    else:
        np.save(p, raw.astype(np.int32))
    out = tio.read_depth(p, **kwargs)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, raw / per_m, rtol=1e-7)


@pytest.mark.parametrize(("unit", "per_m"), [(None, 1.0), ("m", 1.0), ("mm", 1000.0), ("cm", 100.0)])
@pytest.mark.parametrize("suffix", [".exr", ".npy"])
def test_float_depth_units(tmp_path, unit, per_m: float, suffix: str) -> None:
    stored = np.array([[0.0, 0.75], [1.0, 2.0]], np.float32) * np.float32(per_m)
    p = tmp_path / f"d{suffix}"
    if suffix == ".exr":
        assert tio.cv2().imwrite(str(p), stored)
    else:
        np.save(p, stored.astype(np.float64))
    out = tio.read_depth(p, depth_unit=unit) if unit else tio.read_depth(p)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, [[0.0, 0.75], [1.0, 2.0]], rtol=1e-7)


@pytest.mark.parametrize("suffix", [".exr", ".npy"])
def test_float_depth_refuses_a_depth_scale(tmp_path, suffix: str) -> None:
    p = tmp_path / f"d{suffix}"
    d = np.array([[0.5]], np.float32)
    tio.cv2().imwrite(str(p), d) if suffix == ".exr" else np.save(p, d)
    with pytest.raises(InputError, match=r"holds float depth.*--depth-scale is for integer images"):
        tio.read_depth(p, depth_scale=1000.0)


def test_millimetre_floats_without_a_unit_are_refused(tmp_path) -> None:
    np.save(tmp_path / "mm.npy", np.full((2, 2), 750.0, np.float32))
    with pytest.raises(InputError, match="looks like millimetres"):
        tio.read_depth(tmp_path / "mm.npy")
    np.testing.assert_allclose(tio.read_depth(tmp_path / "mm.npy", depth_unit="mm"), np.full((2, 2), 0.75))
    tio.cv2().imwrite(str(tmp_path / "mm.exr"), np.full((2, 2), 750.0, np.float32))
    with pytest.raises(InputError, match="looks like millimetres"):
        tio.read_depth(tmp_path / "mm.exr")
    # a millimetre PNG read as metres is refused too (values are checked after the unit is applied)
    tio.cv2().imwrite(str(tmp_path / "raw.png"), RAW)
    with pytest.raises(InputError, match="looks like millimetres"):
        tio.read_depth(tmp_path / "raw.png", depth_unit="m")


def test_nan_policy(tmp_path) -> None:
    d = np.array([[np.nan, 0.5], [np.inf, 1.0]], np.float32)
    np.save(tmp_path / "n.npy", d)
    tio.cv2().imwrite(str(tmp_path / "n.exr"), d)
    for name in ("n.npy", "n.exr"):
        with pytest.raises(InputError, match="2 NaN/inf pixels"):
            tio.read_depth(tmp_path / name)
        np.testing.assert_array_equal(tio.read_depth(tmp_path / name, nonfinite="zero"), [[0.0, 0.5], [0.0, 1.0]])
    with pytest.raises(InputError, match=r"nonfinite policy must be 'raise' or 'zero', got 'drop'"):
        tio.read_depth(tmp_path / "n.npy", nonfinite="drop")
    # read_depth_exr alone zeroes them by default
    np.testing.assert_array_equal(tio.read_depth_exr(tmp_path / "n.exr"), [[0.0, 0.5], [0.0, 1.0]])


def test_read_depth_exr_units_and_channels(tmp_path) -> None:
    mm = np.array([[0.0, 500.0], [1250.0, 2000.0]], np.float32)
    tio.cv2().imwrite(str(tmp_path / "mm.exr"), mm)
    np.testing.assert_allclose(tio.read_depth_exr(tmp_path / "mm.exr", units_per_m=1000.0),
                               [[0.0, 0.5], [1.25, 2.0]])
    rgb = np.stack([mm / 1000.0, np.full_like(mm, 9.0), np.full_like(mm, 7.0)], axis=-1)
    tio.cv2().imwrite(str(tmp_path / "c.exr"), rgb.astype(np.float32))
    np.testing.assert_allclose(tio.read_depth_exr(tmp_path / "c.exr"), [[0.0, 0.5], [1.25, 2.0]])  # first channel
    with pytest.raises(InputError, match="depth_scale must be a positive number"):
        tio.read_depth_exr(tmp_path / "mm.exr", units_per_m=0.0)
    with pytest.raises(InputError, match="depth file not found"):
        tio.read_depth_exr(tmp_path / "none.exr")


def test_write_depth_exr_round_trip(tmp_path) -> None:
    d = np.array([[0.0, 0.25], [0.5, 1.75]], np.float64)
    tio.write_depth_exr(tmp_path / "d.exr", d)
    back = tio.cv2().imread(str(tmp_path / "d.exr"), tio.cv2().IMREAD_UNCHANGED)
    assert back.dtype == np.float32
    np.testing.assert_array_equal(back, d.astype(np.float32))


def test_read_depth_argument_checks(tmp_path, raw_png) -> None:
    with pytest.raises(InputError, match=r"^give either depth_scale or depth_unit, not both$"):
        tio.read_depth(raw_png, depth_scale=1000.0, depth_unit="mm")
    with pytest.raises(InputError, match=r"^depth_unit must be one of \['cm', 'm', 'mm'\], got 'in'$"):
        tio.read_depth(raw_png, depth_unit="in")
    with pytest.raises(InputError, match="depth_scale must be a positive number"):
        tio.read_depth(raw_png, depth_scale=-1.0)
    with pytest.raises(InputError, match=r"unknown depth format '\.jpg'; use a 16-bit \.png, \.exr or \.npy"):
        tio.read_depth(tmp_path / "d.jpg")
    with pytest.raises(InputError, match="depth file not found"):
        tio.read_depth(tmp_path / "none.png")


@pytest.mark.parametrize("suffix", [".tif", ".tiff", ".PNG"])
def test_other_integer_suffixes(tmp_path, suffix: str) -> None:
    p = tmp_path / f"raw{suffix}"
    tio.cv2().imwrite(str(p), RAW)
    np.testing.assert_allclose(tio.read_depth(p, depth_unit="cm"), RAW / 100.0, rtol=1e-7)


# ------------------------------------------------------------------ GraspNet factor_depth
def test_graspnet_factor_depth(tmp_path) -> None:
    savemat(tmp_path / "m.mat", {"factor_depth": np.array([[4000.0]])})
    f = tio.read_graspnet_factor_depth(tmp_path / "m.mat")
    assert f == 4000.0 and isinstance(f, float)
    savemat(tmp_path / "none.mat", {"intrinsic_matrix": np.eye(3)})
    with pytest.raises(InputError, match="no 'factor_depth' entry; give --depth-scale"):
        tio.read_graspnet_factor_depth(tmp_path / "none.mat")
    for bad in (np.array([[0.0]]), np.array([[-1.0]]), np.array([[1000.0, 1000.0]]), np.array([[np.inf]])):
        savemat(tmp_path / "b.mat", {"factor_depth": bad})
        with pytest.raises(InputError, match="'factor_depth' must be one positive number"):
            tio.read_graspnet_factor_depth(tmp_path / "b.mat")
    with pytest.raises(InputError, match="meta file not found"):
        tio.read_graspnet_factor_depth(tmp_path / "missing.mat")


# ------------------------------------------------------------------ file-level failures name the file and the fix
def test_undecodable_depth_files_name_what_was_expected(tmp_path) -> None:
    (tmp_path / "bad.png").write_bytes(b"\x89PNG not really")
    with pytest.raises(InputError, match=r"bad\.png: cannot decode as a 16-bit depth image"):
        tio.read_depth(tmp_path / "bad.png")
    (tmp_path / "bad.exr").write_bytes(b"v/1\x01 not an exr")
    with pytest.raises(InputError, match=r"bad\.exr: cannot decode as an EXR depth image"):
        tio.read_depth(tmp_path / "bad.exr")


def test_one_pixel_depth_images_are_fine(tmp_path) -> None:
    tio.cv2().imwrite(str(tmp_path / "one.png"), np.array([[1500]], np.uint16))
    np.testing.assert_allclose(tio.read_depth(tmp_path / "one.png"), [[1.5]])
    tio.cv2().imwrite(str(tmp_path / "one.exr"), np.array([[0.75]], np.float32))
    np.testing.assert_allclose(tio.read_depth(tmp_path / "one.exr"), [[0.75]])


def test_npy_depth_files_that_are_not_plain_numeric_arrays(tmp_path) -> None:
    np.save(tmp_path / "b.npy", np.ones((2, 2), bool))
    with pytest.raises(InputError, match=r"b\.npy: depth must be numeric, got dtype bool"):
        tio.read_depth(tmp_path / "b.npy")
    np.save(tmp_path / "o.npy", np.array([[0.5, None]], dtype=object), allow_pickle=True)
    with pytest.raises(InputError,
                       match=r"o\.npy: not a readable \.npy array \(ValueError: .*write it with numpy\.save$"):
        tio.read_depth(tmp_path / "o.npy")
    np.savez(tmp_path / "z.npz", d=np.ones((2, 2), np.float32))
    (tmp_path / "z.npz").rename(tmp_path / "z.npy")
    with pytest.raises(InputError, match=r"z\.npy: an \.npz archive, not an \.npy array; save one array"):
        tio.read_depth(tmp_path / "z.npy")
    (tmp_path / "t.npy").write_bytes(b"\x93NUMPY truncated")
    with pytest.raises(InputError, match=r"t\.npy: not a readable \.npy array"):
        tio.read_depth(tmp_path / "t.npy")
    with pytest.raises(InputError, match=r"^array file not found: "):
        tio.load_npy(tmp_path / "missing.npy")
    with pytest.raises(InputError, match=r"b\.npy: array must be numeric"):
        tio.load_npy(tmp_path / "b.npy")


def test_depth_errors_name_the_file(tmp_path) -> None:
    np.save(tmp_path / "neg.npy", np.array([[-0.5, 0.5]], np.float32))
    with pytest.raises(InputError, match=r"neg\.npy has 1 negative values"):
        tio.read_depth(tmp_path / "neg.npy")
    tio.cv2().imwrite(str(tmp_path / "neg.exr"), np.array([[-0.5, 0.5]], np.float32))
    with pytest.raises(InputError, match=r"neg\.exr has 1 negative values"):
        tio.read_depth(tmp_path / "neg.exr")
    with pytest.raises(InputError, match=r"neg\.exr has 1 negative values"):
        tio.read_depth_exr(tmp_path / "neg.exr", units_per_m=2.0)
    np.save(tmp_path / "f.npy", np.array([[0.5]], np.float32))
    with pytest.raises(InputError, match=r"f\.npy holds float depth \(float32\): --depth-scale is for integer images; "
                                         r"give --depth-unit mm\|cm\|m$"):
        tio.read_depth(tmp_path / "f.npy", depth_scale=1000.0)
    tio.cv2().imwrite(str(tmp_path / "f.exr"), np.array([[0.5]], np.float32))
    with pytest.raises(InputError, match=r"f\.exr holds float depth: --depth-scale is for integer images; give "
                                         r"--depth-unit mm\|cm\|m$"):
        tio.read_depth(tmp_path / "f.exr", depth_scale=1000.0)


def test_exr_units_other_than_one_are_divided(tmp_path) -> None:
    tio.cv2().imwrite(str(tmp_path / "h.exr"), np.array([[1.0, 3.0]], np.float32))
    np.testing.assert_allclose(tio.read_depth_exr(tmp_path / "h.exr", units_per_m=2.0), [[0.5, 1.5]])
    out = tio.read_depth_exr(tmp_path / "h.exr")
    assert out.dtype == np.float32 and out.tolist() == [[1.0, 3.0]]


def test_depth_writers_take_any_file_name_and_default_to_millimetres(tmp_path) -> None:
    d = np.array([[0.0, 1.0]], np.float32)
    tio.write_depth_png(tmp_path / "depth_no_suffix", d)
    raw = tio.cv2().imread(str(tmp_path / "depth_no_suffix"), tio.cv2().IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.tolist() == [[0, 1000]]  # default 1000 units per metre
    tio.write_depth_exr(tmp_path / "exr_no_suffix", d)
    back = tio.cv2().imread(str(tmp_path / "exr_no_suffix"), tio.cv2().IMREAD_UNCHANGED | tio.cv2().IMREAD_ANYDEPTH)
    np.testing.assert_array_equal(back, d)


def test_depth_to_uint16_suggests_the_largest_scale_that_fits() -> None:
    # 0.7 m at 100000 units/m is 70000 > 65535: the largest scale is 65535 / 0.7 = 93621.4
    with pytest.raises(InputError, match=r"use depth_scale <= 93621$"):
        tio.depth_to_uint16(np.array([[0.7]], np.float32), depth_scale=100000.0)


def test_graspnet_factor_depth_edges(tmp_path) -> None:
    savemat(tmp_path / "one.mat", {"factor_depth": np.array([[1.0]])})
    assert tio.read_graspnet_factor_depth(tmp_path / "one.mat") == 1.0  # metres: a valid factor
    savemat(tmp_path / "s.mat", {"factor_depth": "abc"})
    with pytest.raises(InputError, match=r"s\.mat: 'factor_depth' is not a number \(.*give --depth-scale instead$"):
        tio.read_graspnet_factor_depth(tmp_path / "s.mat")
    savemat(tmp_path / "five.mat", {"factor_depth": np.array([[1.0, 2.0, 3.0, 4.0, 5.0]])})
    with pytest.raises(InputError, match=r"got \[1\.0, 2\.0, 3\.0, 4\.0\]; give --depth-scale instead$"):
        tio.read_graspnet_factor_depth(tmp_path / "five.mat")
