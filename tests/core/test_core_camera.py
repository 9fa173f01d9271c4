import json

import numpy as np
import pytest
import yaml
from scipy.io import savemat

from transgrasp.core import CameraIntrinsics, InputError


def test_convention_cropped_intrinsics_keep_every_ray():
    intr = CameraIntrinsics(615.0, 616.0, 319.5, 239.5, 640, 480)
    crop = intr.cropped(100, 50, 200, 120)
    assert (crop.fx, crop.fy, crop.cx, crop.cy, crop.width, crop.height) == (615.0, 616.0, 219.5, 189.5, 200, 120)
    # pixel (u, v) of the crop is pixel (u + 100, v + 50) of the image: the same ray direction
    u, v = 17.0, 33.0
    ray_crop = ((u - crop.cx) / crop.fx, (v - crop.cy) / crop.fy)
    assert ray_crop == ((u + 100 - intr.cx) / intr.fx, (v + 50 - intr.cy) / intr.fy)
    assert intr.cropped(0, 0, 640, 480) == intr


@pytest.mark.parametrize(("window", "msg"), [((0, 0, 0, 10), "positive size"), ((-1, 0, 10, 10), "leaves"),
                                             ((600, 0, 41, 10), "leaves"), ((0, 470, 10, 11), "leaves")])
def test_cropped_intrinsics_rejections(window, msg):
    with pytest.raises(InputError, match=msg):
        CameraIntrinsics(615.0, 616.0, 319.5, 239.5, 640, 480).cropped(*window)


def test_K_round_trip():
    intr = CameraIntrinsics(615.0, 616.0, 319.5, 239.5, 640, 480)
    assert CameraIntrinsics.from_K(intr.K, 640, 480) == intr
    assert intr.shape == (480, 640)


def test_scaled_keeps_pixel_centre_convention():
    intr = CameraIntrinsics(600.0, 600.0, 319.5, 239.5, 640, 480)
    half = intr.scaled(320, 240)
    # the optical centre is the image centre before and after: (W-1)/2
    assert half.cx == pytest.approx(159.5)
    assert half.cy == pytest.approx(119.5)
    assert half.fx == pytest.approx(300.0)
    # a point projecting to the left edge of pixel 0 (u = -0.5) still does after scaling
    x_over_z = (-0.5 - intr.cx) / intr.fx
    assert half.fx * x_over_z + half.cx == pytest.approx(-0.5)


def test_cleargrasp_yaml_and_json(tmp_path):
    p = tmp_path / "camera_intrinsics.yaml"
    p.write_text(yaml.safe_dump({"fx": 370.0, "fy": 371.0, "cx": 255.5, "cy": 143.5, "xres": 512, "yres": 288}))
    intr = CameraIntrinsics.from_file(p)
    assert (intr.fx, intr.cy, intr.width, intr.height) == (370.0, 143.5, 512, 288)
    # asked for a smaller image: scaled
    small = CameraIntrinsics.from_file(p, width=256, height=144)
    assert small.fx == pytest.approx(185.0)
    j = tmp_path / "k.json"
    j.write_text(json.dumps({"K": intr.K.tolist(), "width": 512, "height": 288}))
    assert CameraIntrinsics.from_file(j) == intr


def test_yaml_without_size_needs_size(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("fx: 1.0\nfy: 1.0\ncx: 0.0\ncy: 0.0\n")
    with pytest.raises(InputError, match="no image size"):
        CameraIntrinsics.from_file(p)
    assert CameraIntrinsics.from_file(p, width=4, height=3).width == 4


def test_transcg_npy_and_graspnet_mat(tmp_path):
    K = np.array([[909.0, 0, 643.5], [0, 908.0, 349.2], [0, 0, 1]])
    np.save(tmp_path / "camIntrinsics-D435.npy", K)
    intr = CameraIntrinsics.from_file(tmp_path / "camIntrinsics-D435.npy")
    assert (intr.width, intr.height, intr.cx) == (1280, 720, 643.5)
    savemat(tmp_path / "0000.mat", {"intrinsic_matrix": K, "factor_depth": np.array([[1000.0]])})
    assert CameraIntrinsics.from_file(tmp_path / "0000.mat").fy == 908.0


@pytest.mark.parametrize(
    "kwargs, msg",
    [
        ({"fx": -1.0}, "positive"),
        ({"width": 0}, "positive integer"),
        ({"cx": float("nan")}, "finite"),
    ],
)
def test_bad_intrinsics(kwargs, msg):
    base = {"fx": 600.0, "fy": 600.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480}
    base.update(kwargs)
    with pytest.raises(InputError, match=msg):
        CameraIntrinsics(**base)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        CameraIntrinsics.from_file(tmp_path / "missing.yaml")
    (tmp_path / "k.txt").write_text("1")
    with pytest.raises(InputError, match="unknown intrinsics format"):
        CameraIntrinsics.from_file(tmp_path / "k.txt")
    with pytest.raises(InputError, match="skew"):
        CameraIntrinsics.from_K(np.array([[1, 0.5, 0], [0, 1, 0], [0, 0, 1.0]]), 2, 2)
