import numpy as np
import pytest

from transgrasp.core import CameraIntrinsics, InputError, Instances, RGBDFrame, RigidTransform

K = CameraIntrinsics(100.0, 100.0, 3.5, 2.5, 8, 6)


def _rgb():
    return np.zeros((6, 8, 3), np.uint8)


def test_valid_frame():
    d = np.full((6, 8), 0.6, np.float64)
    f = RGBDFrame(_rgb(), d, K)
    assert f.depth_m.dtype == np.float32 and f.shape == (6, 8)
    assert f.valid_depth_fraction == 1.0


def test_uint16_depth_is_rejected_with_hint():
    with pytest.raises(InputError, match="raw sensor units"):
        RGBDFrame(_rgb(), np.full((6, 8), 600, np.uint16), K)


def test_millimetre_floats_are_rejected():
    with pytest.raises(InputError, match="looks like millimetres"):
        RGBDFrame(_rgb(), np.full((6, 8), 600.0, np.float32), K)


def test_nan_depth_policy():
    d = np.full((6, 8), 0.5, np.float32)
    d[0, :3] = np.nan
    d[1, 0] = np.inf
    with pytest.raises(InputError, match="4 NaN/inf pixels"):
        RGBDFrame(_rgb(), d, K)
    f = RGBDFrame(_rgb(), d, K, nonfinite="zero")
    assert f.n_nonfinite_zeroed == 4
    assert (f.depth_m == 0).sum() == 4


@pytest.mark.parametrize(
    "rgb, depth, msg",
    [
        (np.zeros((6, 8, 4), np.uint8), np.ones((6, 8), np.float32), "alpha"),
        (np.zeros((6, 8, 3), np.float32), np.ones((6, 8), np.float32), "uint8"),
        (np.zeros((6, 8, 3), np.uint8), np.ones((5, 8), np.float32), "register"),
        (np.zeros((6, 8, 3), np.uint8), -np.ones((6, 8), np.float32), "negative"),
    ],
)
def test_bad_frames(rgb, depth, msg):
    with pytest.raises(InputError, match=msg):
        RGBDFrame(rgb, depth, K)


def test_intrinsics_size_and_pose_frames():
    with pytest.raises(InputError, match="scaled"):
        RGBDFrame(np.zeros((3, 4, 3), np.uint8), np.ones((3, 4), np.float32), K)
    T_wrong = RigidTransform.identity("cam")
    with pytest.raises(InputError, match="from 'cam' to 'base'"):
        RGBDFrame(_rgb(), np.ones((6, 8), np.float32), K, T_base_cam=T_wrong)
    T = RigidTransform(np.eye(3), [0, 0, 1], "cam", "base")
    assert RGBDFrame(_rgb(), np.ones((6, 8), np.float32), K, T_base_cam=T).T_base_cam is T


def test_instances_validation_and_id_image():
    masks = np.zeros((2, 6, 8), bool)
    masks[0, :3] = True
    masks[1, 2:] = True
    inst = Instances([[0, 0, 8, 3], [0, 2, 8, 6]], [1, 2], [0.9, 0.5], masks, np.zeros((6, 8)))
    ids = inst.id_image()
    assert ids[0, 0] == 1 and ids[5, 0] == 2
    assert ids[2, 0] == 1  # overlap row: the higher-scored instance is on top
    with pytest.raises(InputError, match="bool"):
        Instances([[0, 0, 1, 1]], [1], [0.5], masks[:1].astype(np.uint8), np.zeros((6, 8)))
    with pytest.raises(InputError, match="labels has 1"):
        Instances(np.zeros((2, 4)), [1], [0.5, 0.4], masks, np.zeros((6, 8)))
    assert len(Instances.empty(6, 8)) == 0


def test_with_depth_keeps_the_frame_and_checks_only_what_a_stage_gets_wrong(monkeypatch):
    T = RigidTransform(np.eye(3), [0, 0, 1], "cam", "base")
    f = RGBDFrame(_rgb(), np.full((6, 8), 0.6, np.float32), K, T_base_cam=T)
    completed = np.full((6, 8), 0.55, np.float32)
    # the door's check (with its median) does not run again
    import transgrasp.core.frame as frame_module

    monkeypatch.setattr(frame_module, "validate_depth_m", lambda *a, **k: pytest.fail("depth checked twice"))
    g = f.with_depth(completed)
    assert g.depth_m is completed and g.intrinsics == f.intrinsics and g.T_base_cam is f.T_base_cam
    assert f.depth_m[0, 0] == np.float32(0.6)  # the input frame is untouched
    assert f.with_depth(completed.astype(np.float64)).depth_m.dtype == np.float32


@pytest.mark.parametrize(
    ("depth", "msg"),
    [
        (np.full((6, 7), 0.5, np.float32), r"is \(6, 7\) but the frame is \(6, 8\)"),
        (np.full((6, 8), 500, np.uint16), "must be float metres"),
        (np.where(np.eye(6, 8) > 0, np.nan, 0.5).astype(np.float32), "6 NaN/inf"),
        (np.full((6, 8), -0.1, np.float32), "48 negative"),
    ],
)
def test_with_depth_rejections(depth, msg):
    f = RGBDFrame(_rgb(), np.full((6, 8), 0.6, np.float32), K)
    with pytest.raises(InputError, match=msg):
        f.with_depth(depth, name="completed depth")


def test_cropped_frame_is_the_window_with_shifted_intrinsics():
    rgb = np.arange(6 * 8 * 3, dtype=np.uint8).reshape(6, 8, 3)
    depth = np.linspace(0.5, 0.7, 48, dtype=np.float32).reshape(6, 8)
    f = RGBDFrame(rgb, depth, K)
    c = f.cropped(2, 1, 4, 3)
    assert c.shape == (3, 4) and c.intrinsics == K.cropped(2, 1, 4, 3)
    np.testing.assert_array_equal(c.depth_m, depth[1:4, 2:6])
    np.testing.assert_array_equal(c.rgb, rgb[1:4, 2:6])
    with pytest.raises(InputError, match="leaves the 8x6 image"):
        f.cropped(6, 0, 4, 3)


def test_from_checked_depth_still_checks_everything_but_the_depth():
    depth = np.full((6, 8), 0.6, np.float32)
    f = RGBDFrame.from_checked_depth(_rgb(), depth, K)
    assert f.depth_m is depth and f.n_nonfinite_zeroed == 0
    with pytest.raises(InputError, match="register/resize depth"):
        RGBDFrame.from_checked_depth(np.zeros((5, 8, 3), np.uint8), depth, K)
    with pytest.raises(InputError, match="intrinsics are for"):
        RGBDFrame.from_checked_depth(_rgb(), depth, CameraIntrinsics(100.0, 100.0, 3.5, 2.5, 16, 12))
