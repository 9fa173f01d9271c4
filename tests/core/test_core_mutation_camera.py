"""``CameraIntrinsics``: non-uniform resizes, every validation boundary and every file form (mutation tests).

Expected numbers are computed by hand with the pixel-centre convention ``c -> (c + 0.5) s - 0.5``.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml
from scipy.io import savemat

from transgrasp.core import CameraIntrinsics, D435_COLOR_640x480, InputError

TCG = CameraIntrinsics(fx=909.0, fy=908.0, cx=643.5, cy=349.2, width=1280, height=720)


# ------------------------------------------------------------------ scaled (survivor 3)
def test_scaled_non_uniform_uses_the_y_factor_for_fy_and_cy() -> None:
    """Regression (mutation survivor): with different x and y factors fy could be scaled by the x factor."""
    s = TCG.scaled(640, 480)  # sx = 1/2, sy = 2/3
    assert s.fx == pytest.approx(454.5, abs=1e-9)  # 909 / 2
    assert s.fy == pytest.approx(605.0 + 1.0 / 3.0, abs=1e-9)  # 908 * 2/3
    assert s.cx == pytest.approx(321.5, abs=1e-9)  # (643.5 + 0.5) / 2 - 0.5
    assert s.cy == pytest.approx(232.0 + 19.0 / 30.0, abs=1e-9)  # (349.2 + 0.5) * 2/3 - 0.5 = 232.6333...
    assert (s.width, s.height) == (640, 480) and s.shape == (480, 640)


def test_scaled_1280x720_to_320x240() -> None:
    s = TCG.scaled(320, 240)  # sx = 1/4, sy = 1/3
    assert s.fx == pytest.approx(227.25, abs=1e-9)
    assert s.fy == pytest.approx(302.0 + 2.0 / 3.0, abs=1e-9)
    assert s.cx == pytest.approx(160.5, abs=1e-9)  # 644 / 4 - 0.5
    assert s.cy == pytest.approx(116.0 + 1.0 / 15.0, abs=1e-9)  # 349.7 / 3 - 0.5 = 116.0667
    assert type(s.width) is int and type(s.height) is int


def test_scaled_up_and_to_one_pixel() -> None:
    s = CameraIntrinsics(100.0, 200.0, 1.5, 0.5, 4, 2).scaled(8, 6)  # sx = 2, sy = 3
    assert (s.fx, s.fy, s.cx, s.cy) == (200.0, 600.0, 3.5, 2.5)
    one = CameraIntrinsics(100.0, 200.0, 1.5, 0.5, 4, 2).scaled(1, 1)  # sx = 1/4, sy = 1/2
    assert (one.fx, one.fy, one.cx, one.cy) == (25.0, 100.0, 0.0, 0.0)


@pytest.mark.parametrize(("w", "h"), [(0, 480), (640, 0), (-1, 480), (640, -1), (0, 0)])
def test_scaled_rejects_a_non_positive_size(w: int, h: int) -> None:
    with pytest.raises(InputError, match=rf"cannot scale intrinsics to {w}x{h}; give a positive size"):
        TCG.scaled(w, h)


# ------------------------------------------------------------------ construction
@pytest.mark.parametrize(
    ("kwargs", "msg"),
    [
        ({"fx": 0.0}, r"focal lengths must be positive pixels, got fx=0.0, fy=600.0"),
        ({"fy": 0.0}, r"focal lengths must be positive pixels, got fx=600.0, fy=0.0"),
        ({"fy": -2.0}, r"got fx=600.0, fy=-2.0"),
        ({"fx": float("inf")}, r"CameraIntrinsics.fx is inf; intrinsics must be finite numbers"),
        ({"fy": float("nan")}, r"CameraIntrinsics.fy is nan"),
        ({"cy": float("-inf")}, r"CameraIntrinsics.cy is -inf"),
        ({"width": 0}, r"CameraIntrinsics.width must be a positive integer.*got 0"),
        ({"height": -3}, r"CameraIntrinsics.height must be a positive integer.*got -3"),
        ({"width": 2.5}, r"CameraIntrinsics.width must be a positive integer.*got 2.5"),
        ({"height": 479.5}, r"CameraIntrinsics.height must be a positive integer.*got 479.5"),
    ],
)
def test_bad_values_name_the_field(kwargs, msg) -> None:
    base = {"fx": 600.0, "fy": 600.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480}
    base.update(kwargs)
    with pytest.raises(InputError, match=msg):
        CameraIntrinsics(**base)


def test_values_are_normalised_to_float_and_int() -> None:
    c = CameraIntrinsics(np.float32(600), 601, np.int64(3), 4, np.int64(8), 6.0)  # type: ignore[arg-type]
    assert [type(v) for v in (c.fx, c.fy, c.cx, c.cy)] == [float] * 4
    assert type(c.width) is int and type(c.height) is int
    assert (c.width, c.height) == (8, 6)
    one = CameraIntrinsics(1e-6, 1e-6, -5.0, -5.0, 1, 1)  # tiny but positive focal lengths, 1x1 image
    assert (one.width, one.height) == (1, 1)


def test_K_shape_and_dict() -> None:
    c = CameraIntrinsics(615.0, 616.0, 319.5, 239.5, 640, 480)
    np.testing.assert_array_equal(c.K, [[615.0, 0.0, 319.5], [0.0, 616.0, 239.5], [0.0, 0.0, 1.0]])
    assert c.K.dtype == np.float64
    assert c.shape == (480, 640)
    assert c.to_dict() == {"fx": 615.0, "fy": 616.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    assert D435_COLOR_640x480.to_dict() == {"fx": 615.0, "fy": 615.0, "cx": 319.5, "cy": 239.5, "width": 640,
                                            "height": 480}


# ------------------------------------------------------------------ from_K
def test_from_K_reads_each_entry() -> None:
    K = [[909, 0, 643], [0, 908, 349], [0, 0, 1]]  # integers: still read as floats
    c = CameraIntrinsics.from_K(K, 1280, 720)  # type: ignore[arg-type]
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (909.0, 908.0, 643.0, 349.0, 1280, 720)


@pytest.mark.parametrize(("i", "j", "value"), [(0, 1, 2e-9), (0, 1, -2e-9), (2, 2, 1.0 + 2e-9), (2, 2, 1.0 - 2e-9),
                                               (2, 0, 2e-9), (2, 1, -2e-9)])
def test_from_K_rejects_skew_and_a_bad_last_row(i: int, j: int, value: float) -> None:
    K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
    K[i, j] = value
    with pytest.raises(InputError, match=r"camera matrix must be \[\[fx,0,cx\],\[0,fy,cy\],\[0,0,1\]\] \(no skew\)"):
        CameraIntrinsics.from_K(K, 640, 480)


@pytest.mark.parametrize(("i", "j", "value"), [(0, 1, 5e-10), (2, 2, 1.0 + 5e-10), (2, 0, 5e-10), (2, 1, -5e-10),
                                               (1, 0, 0.3)])
def test_from_K_accepts_rounding_below_1e_9(i: int, j: int, value: float) -> None:
    K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
    K[i, j] = value
    assert CameraIntrinsics.from_K(K, 640, 480).fx == 600.0


def test_from_K_rejects_a_non_3x3_matrix() -> None:
    with pytest.raises(InputError, match=r"camera matrix K must be 3x3, got shape \(2, 3\)"):
        CameraIntrinsics.from_K(np.zeros((2, 3)), 640, 480)


# ------------------------------------------------------------------ mappings (yaml / json)
def _write_json(tmp_path, data, name="k.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


K_LIST = [[370.0, 0.0, 255.5], [0.0, 371.0, 143.5], [0.0, 0.0, 1.0]]


@pytest.mark.parametrize("key", ["K", "intrinsic_matrix", "camera_matrix"])
def test_json_matrix_keys(tmp_path, key: str) -> None:
    c = CameraIntrinsics.from_file(_write_json(tmp_path, {key: K_LIST, "width": 512, "height": 288}))
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (370.0, 371.0, 255.5, 143.5, 512, 288)


def test_json_flat_matrix_and_ros_camera_info(tmp_path) -> None:
    flat = [v for row in K_LIST for v in row]
    c = CameraIntrinsics.from_file(_write_json(tmp_path, {"K": flat, "width": 512, "height": 288}))
    assert (c.fx, c.fy, c.cx, c.cy) == (370.0, 371.0, 255.5, 143.5)
    p = tmp_path / "ros.yaml"
    p.write_text(yaml.safe_dump({"image_width": 512, "image_height": 288,
                                 "camera_matrix": {"rows": 3, "cols": 3, "data": [int(v) if v == int(v) else v
                                                                                 for v in flat]}}))
    r = CameraIntrinsics.from_file(p)
    assert (r.fx, r.fy, r.cx, r.cy, r.width, r.height) == (370.0, 371.0, 255.5, 143.5, 512, 288)


def test_ros_dict_without_data_is_not_a_matrix(tmp_path) -> None:
    p = _write_json(tmp_path, {"K": {"rows": 3}, "fx": 1.0, "fy": 2.0, "cx": 0.5, "cy": 0.5, "w": 4, "h": 3})
    with pytest.raises((InputError, TypeError, ValueError)):
        CameraIntrinsics.from_file(p)


@pytest.mark.parametrize(("wkey", "hkey"), [("width", "height"), ("image_width", "image_height"), ("xres", "yres"),
                                            ("img_width", "img_height"), ("w", "h")])
def test_size_keys(tmp_path, wkey: str, hkey: str) -> None:
    c = CameraIntrinsics.from_file(_write_json(tmp_path, {"fx": 10.0, "fy": 11.0, "cx": 1.5, "cy": 2.5,
                                                          wkey: 4, hkey: 6}))
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (10.0, 11.0, 1.5, 2.5, 4, 6)


def test_size_keys_skip_none_and_take_the_first(tmp_path) -> None:
    data = {"fx": 10.0, "fy": 11.0, "cx": 1.5, "cy": 2.5, "width": None, "image_width": 4, "w": 99,
            "height": 6, "h": 98}
    c = CameraIntrinsics.from_file(_write_json(tmp_path, data))
    assert (c.width, c.height) == (4, 6)


def test_our_dataset_meta_json_nests_the_intrinsics(tmp_path) -> None:
    meta = {"intrinsics": {"fx": 10.0, "fy": 11.0, "cx": 1.5, "cy": 2.5, "width": 4, "height": 6}, "scene": 3}
    c = CameraIntrinsics.from_json(_write_json(tmp_path, meta))
    assert (c.fx, c.width) == (10.0, 4)
    # a non-mapping "intrinsics" entry is left alone: the top level is read
    flat = {"intrinsics": [1, 2], "fx": 20.0, "fy": 21.0, "cx": 1.5, "cy": 2.5, "width": 4, "height": 6}
    assert CameraIntrinsics.from_json(_write_json(tmp_path, flat)).fx == 20.0


def test_file_size_then_requested_size(tmp_path) -> None:
    data = {"fx": 400.0, "fy": 300.0, "cx": 399.5, "cy": 299.5, "width": 800, "height": 600}
    p = _write_json(tmp_path, data)
    same = CameraIntrinsics.from_file(p, width=800, height=600)
    assert (same.fx, same.cx) == (400.0, 399.5)
    half = CameraIntrinsics.from_file(p, width=400, height=200)  # sx = 1/2, sy = 1/3
    assert (half.fx, half.fy, half.cx, half.cy) == (200.0, 100.0, 199.5, 99.5)
    assert (half.width, half.height) == (400, 200)
    # only one of width/height: the file's own size stands
    w_only = CameraIntrinsics.from_file(p, width=400)
    assert (w_only.width, w_only.height, w_only.fx) == (800, 600, 400.0)
    h_only = CameraIntrinsics.from_json(p, height=200)
    assert (h_only.width, h_only.height, h_only.fy) == (800, 600, 300.0)
    y = tmp_path / "c.yaml"
    y.write_text(yaml.safe_dump(data))
    yh = CameraIntrinsics.from_cleargrasp_yaml(y, 400, 200)
    assert (yh.fy, yh.cy, yh.height) == (100.0, 99.5, 200)


def test_sizeless_files_take_the_given_size(tmp_path) -> None:
    p = _write_json(tmp_path, {"fx": 10.0, "fy": 11.0, "cx": 1.5, "cy": 2.5})
    c = CameraIntrinsics.from_file(p, width=4, height=6)
    assert (c.width, c.height, c.fx) == (4, 6, 10.0)
    for kwargs in ({}, {"width": 4}, {"height": 6}):
        with pytest.raises(InputError, match="the file gives no image size; pass width and height"):
            CameraIntrinsics.from_file(p, **kwargs)
    only_w = _write_json(tmp_path, {"fx": 10.0, "fy": 11.0, "cx": 1.5, "cy": 2.5, "width": 4}, "w.json")
    with pytest.raises(InputError, match="no image size"):
        CameraIntrinsics.from_file(only_w)
    assert CameraIntrinsics.from_file(only_w, width=4, height=6).height == 6


def test_missing_keys_are_listed(tmp_path) -> None:
    p = _write_json(tmp_path, {"fx": 10.0, "cy": 2.5, "width": 4, "height": 6})
    with pytest.raises(InputError, match=r"k\.json: missing intrinsics keys \['fy', 'cx'\]; expected fx, fy, cx, cy"):
        CameraIntrinsics.from_file(p)


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".YAML", ".Yml"])
def test_yaml_suffixes(tmp_path, suffix: str) -> None:
    p = tmp_path / f"camera_intrinsics{suffix}"
    p.write_text("fx: 10.0\nfy: 11.0\ncx: 1.5\ncy: 2.5\nxres: 4\nyres: 6\n")
    c = CameraIntrinsics.from_file(p)
    assert (c.fx, c.fy, c.width, c.height) == (10.0, 11.0, 4, 6)


def test_unreadable_yaml_names_the_file_and_the_parser_error(tmp_path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("fx: [1, 2\n")
    with pytest.raises(InputError, match=r"c\.yaml: not a readable YAML file \(while parsing a flow sequence in "):
        CameraIntrinsics.from_file(p)
    p.write_text("fx: 1.0\nxres: 4\nyres: 3\n")
    with pytest.raises(InputError, match=r"c\.yaml: missing intrinsics keys \['fy', 'cx', 'cy'\]"):
        CameraIntrinsics.from_file(p)


def test_yaml_and_json_must_be_mappings(tmp_path) -> None:
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match=r"list\.yaml: expected a YAML mapping with fx, fy, cx, cy"):
        CameraIntrinsics.from_file(p)
    j = _write_json(tmp_path, [1, 2], "list.json")
    with pytest.raises(InputError, match=r"list\.json: expected a JSON object with fx, fy, cx, cy"):
        CameraIntrinsics.from_file(j)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match=r"bad\.json: not valid JSON \("):
        CameraIntrinsics.from_file(bad)


# ------------------------------------------------------------------ npy / mat
def test_npy_default_size_and_given_size(tmp_path) -> None:
    np.save(tmp_path / "camIntrinsics-D435.npy", TCG.K)
    c = CameraIntrinsics.from_file(tmp_path / "camIntrinsics-D435.npy")
    assert c == TCG
    assert CameraIntrinsics.from_transcg_npy(tmp_path / "camIntrinsics-D435.npy") == TCG
    # the npy reader takes K as the intrinsics of the size it is told (no rescale)
    d = CameraIntrinsics.from_file(tmp_path / "camIntrinsics-D435.npy", width=640, height=360)
    assert (d.width, d.height, d.fx, d.fy) == (640, 360, 909.0, 908.0)
    w_only = CameraIntrinsics.from_file(tmp_path / "camIntrinsics-D435.npy", width=640)
    assert (w_only.width, w_only.height) == (640, 720)
    h_only = CameraIntrinsics.from_file(tmp_path / "camIntrinsics-D435.npy", height=360)
    assert (h_only.width, h_only.height) == (1280, 360)


def test_npy_with_objects_is_refused(tmp_path) -> None:
    np.save(tmp_path / "obj.npy", np.array([TCG.K, "x"], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match=r"obj\.npy"):
        CameraIntrinsics.from_file(tmp_path / "obj.npy")


def test_npy_must_be_numeric(tmp_path) -> None:
    np.save(tmp_path / "b.npy", np.eye(3, dtype=bool))
    with pytest.raises(InputError, match=r"b\.npy: intrinsics must be numeric, got dtype bool"):
        CameraIntrinsics.from_file(tmp_path / "b.npy")


def test_mat_default_size_and_given_size(tmp_path) -> None:
    savemat(tmp_path / "0000.mat", {"intrinsic_matrix": TCG.K, "factor_depth": np.array([[1000.0]])})
    assert CameraIntrinsics.from_file(tmp_path / "0000.mat") == TCG
    assert CameraIntrinsics.from_graspnet_meta(tmp_path / "0000.mat") == TCG
    d = CameraIntrinsics.from_file(tmp_path / "0000.mat", width=640, height=360)
    assert (d.width, d.height, d.fx) == (640, 360, 909.0)
    w_only = CameraIntrinsics.from_file(tmp_path / "0000.mat", width=640)
    assert (w_only.width, w_only.height) == (640, 720)
    h_only = CameraIntrinsics.from_file(tmp_path / "0000.mat", height=360)
    assert (h_only.width, h_only.height) == (1280, 360)


def test_mat_errors_name_the_file_and_keys(tmp_path) -> None:
    savemat(tmp_path / "m.mat", {"factor_depth": np.array([[1000.0]]), "poses": np.eye(3)})
    with pytest.raises(InputError, match=r"m\.mat: no 'intrinsic_matrix' entry \(keys: \['factor_depth', 'poses'\]\)"):
        CameraIntrinsics.from_file(tmp_path / "m.mat")
    (tmp_path / "bad.mat").write_bytes(b"not a mat file at all")
    with pytest.raises(InputError, match=r"bad\.mat: cannot read as a MATLAB \.mat file \("):
        CameraIntrinsics.from_file(tmp_path / "bad.mat")


@pytest.mark.parametrize("name", ["none.yaml", "none.json", "none.npy", "none.mat"])
def test_missing_files(tmp_path, name: str) -> None:
    with pytest.raises(InputError, match=rf"intrinsics file not found: .*{name}"):
        CameraIntrinsics.from_file(tmp_path / name)


def test_unknown_suffix(tmp_path) -> None:
    (tmp_path / "k.txt").write_text("1")
    with pytest.raises(InputError,
                       match=r"k\.txt: unknown intrinsics format '\.txt'; use \.yaml, \.json, \.npy or \.mat"):
        CameraIntrinsics.from_file(tmp_path / "k.txt")


# ------------------------------------------------------------------ non-numbers and limits
@pytest.mark.parametrize("bad", ["abc", None, [1.0]])
def test_non_numeric_intrinsics_are_named(bad) -> None:
    msg = rf"^CameraIntrinsics\.cx must be a number of pixels, got {re.escape(repr(bad))}$"
    with pytest.raises(InputError, match=msg):
        CameraIntrinsics(600.0, 600.0, bad, 240.0, 640, 480)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [None, "wide", True, 65536, 2.5])
def test_image_sizes_must_be_pixel_counts(bad) -> None:
    msg = rf"^CameraIntrinsics\.width must be a positive integer .*got {re.escape(repr(bad))}$"
    with pytest.raises(InputError, match=msg):
        CameraIntrinsics(600.0, 600.0, 320.0, 240.0, bad, 480)  # type: ignore[arg-type]


def test_the_largest_image_side_is_65535() -> None:
    assert CameraIntrinsics(600.0, 600.0, 320.0, 240.0, 65535, 65535).shape == (65535, 65535)


def test_from_K_reads_numeric_strings_and_names_non_numbers() -> None:
    K = [["600", "0", "320"], ["0", "601", "240"], ["0", "0", "1"]]
    c = CameraIntrinsics.from_K(K, 640, 480)  # type: ignore[arg-type]
    assert (c.fx, c.fy, c.cx, c.cy) == (600.0, 601.0, 320.0, 240.0)
    long_text = "not a matrix " * 10
    with pytest.raises(InputError) as info:
        CameraIntrinsics.from_K(long_text, 640, 480)  # type: ignore[arg-type]
    assert str(info.value) == f"camera matrix K must be a 3x3 array of numbers, got {long_text[:80]!r}"


def test_from_K_accepts_exactly_1e_9() -> None:
    for i, j in ((0, 1), (2, 0), (2, 1)):
        K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
        K[i, j] = 1e-9
        assert CameraIntrinsics.from_K(K, 640, 480).fx == 600.0


def test_a_K_entry_that_is_not_nine_numbers(tmp_path) -> None:
    K = [float(i) + 0.123456789 for i in range(20)]
    p = _write_json(tmp_path, {"K": K, "width": 4, "height": 3})
    with pytest.raises(InputError) as info:
        CameraIntrinsics.from_file(p)
    assert str(info.value) == f"{p}: K must hold 9 numbers (a 3x3 camera matrix), got {str(K)[:80]!r}"


# ------------------------------------------------------------------ cropped
# fx != fy, cx != cy, width != height and x0 != y0, so a swapped field or offset shows
CROP_K = CameraIntrinsics(fx=100.0, fy=50.0, cx=31.5, cy=23.25, width=64, height=48)


def test_cropped_shifts_the_principal_point_by_the_window_origin() -> None:
    c = CROP_K.cropped(10, 4, 20, 16)
    # focal lengths kept; cx = 31.5 - 10, cy = 23.25 - 4; the window's size
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (100.0, 50.0, 21.5, 19.25, 20, 16)
    assert type(c) is CameraIntrinsics and c.shape == (16, 20)


def test_cropped_takes_integral_numbers_as_pixel_counts() -> None:
    c = CROP_K.cropped(10.0, np.int64(4), np.float32(20.0), 16.9)  # int(): 16.9 -> 16
    assert (c.cx, c.cy, c.width, c.height) == (21.5, 19.25, 20, 16)
    assert type(c.width) is int and type(c.height) is int


def test_cropped_windows_on_the_image_border_are_fine() -> None:
    assert CROP_K.cropped(0, 0, 64, 48) == CROP_K
    one = CROP_K.cropped(63, 47, 1, 1)  # the last pixel
    assert (one.cx, one.cy, one.width, one.height) == (-31.5, -23.75, 1, 1)
    right = CROP_K.cropped(44, 0, 20, 48)  # x0 + width == width
    assert (right.cx, right.cy, right.width, right.height) == (-12.5, 23.25, 20, 48)
    bottom = CROP_K.cropped(0, 32, 64, 16)  # y0 + height == height
    assert (bottom.cx, bottom.cy, bottom.width, bottom.height) == (31.5, -8.75, 64, 16)


@pytest.mark.parametrize(("w", "h"), [(0, 16), (20, 0), (-1, 16), (20, -1), (0, 0)])
def test_cropped_rejects_a_non_positive_size(w: int, h: int) -> None:
    with pytest.raises(InputError, match=rf"^cannot crop intrinsics to {w}x{h}; give a positive size$"):
        CROP_K.cropped(0, 0, w, h)


@pytest.mark.parametrize("window", [(-1, 0, 20, 16), (0, -1, 20, 16), (45, 0, 20, 16), (0, 33, 20, 16),
                                    (0, 0, 65, 16), (0, 0, 20, 49), (64, 47, 1, 1), (63, 48, 1, 1)])
def test_cropped_rejects_a_window_outside_the_image(window) -> None:
    x0, y0, w, h = window
    with pytest.raises(InputError, match=rf"^crop {w}x{h} at \({x0}, {y0}\) leaves the 64x48 image; clip the window "
                                         r"to the image first$"):
        CROP_K.cropped(*window)
