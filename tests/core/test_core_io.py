import numpy as np
import pytest
from scipy.io import savemat

from transgrasp.core import InputError
from transgrasp.core import io as tio


def test_depth_png_round_trip(tmp_path):
    d = np.array([[0.0, 0.5004], [1.2344, 3.0]], np.float32)
    tio.write_depth_png(tmp_path / "d.png", d, depth_scale=1000)
    back = tio.read_depth_png(tmp_path / "d.png", depth_scale=1000)
    # 1 mm quantisation, 0 stays 0
    np.testing.assert_allclose(back, [[0.0, 0.500], [1.234, 3.0]], atol=1e-6)
    assert back[0, 0] == 0
    with pytest.raises(InputError, match="does not fit uint16"):
        tio.write_depth_png(tmp_path / "e.png", np.full((2, 2), 70.0, np.float32) / 10, depth_scale=10000)


def test_read_depth_units(tmp_path):
    raw = np.array([[0, 750], [1000, 2000]], np.uint16)
    tio.cv2().imwrite(str(tmp_path / "raw.png"), raw)
    np.testing.assert_allclose(tio.read_depth(tmp_path / "raw.png"), raw / 1000.0)
    np.testing.assert_allclose(tio.read_depth(tmp_path / "raw.png", depth_scale=4000), raw / 4000.0)
    with pytest.raises(InputError, match="either depth_scale or depth_unit"):
        tio.read_depth(tmp_path / "raw.png", depth_scale=1000, depth_unit="mm")


def test_exr_round_trip(tmp_path):
    d = np.array([[0.0, 0.25], [0.5, 1.75]], np.float32)
    tio.write_depth_exr(tmp_path / "d.exr", d)
    np.testing.assert_array_equal(tio.read_depth(tmp_path / "d.exr"), d)


def test_graspnet_factor_depth(tmp_path):
    savemat(tmp_path / "m.mat", {"factor_depth": np.array([[1000.0]]), "intrinsic_matrix": np.eye(3)})
    assert tio.read_graspnet_factor_depth(tmp_path / "m.mat") == 1000.0


def test_rgb_round_trip_and_errors(tmp_path, rng):
    img = rng.integers(0, 255, size=(4, 5, 3), dtype=np.uint8)
    tio.write_rgb(tmp_path / "a.png", img)
    np.testing.assert_array_equal(tio.read_rgb(tmp_path / "a.png"), img)
    (tmp_path / "bad.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match="cannot decode"):
        tio.read_rgb(tmp_path / "bad.png")
    with pytest.raises(InputError, match="not found"):
        tio.read_rgb(tmp_path / "none.png")


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(RuntimeError), tio.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with pytest.raises(InputError, match="does not exist"):
        tio.atomic_save_json(tmp_path / "no" / "x.json", {})
    with pytest.raises(ValueError):
        tio.atomic_save_json(target, {"x": float("nan")})
    assert target.read_text() == "old"


def test_atomic_dir_appears_whole_or_not_at_all(tmp_path):
    import os

    target = tmp_path / "step_00000002"
    with tio.atomic_dir(target) as staging:
        assert staging.parent == tmp_path and staging.name.startswith(".step_00000002.") and not target.exists()
        (staging / "a.txt").write_text("1")
    assert (target / "a.txt").read_text() == "1"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o777 & ~umask  # not mkdtemp's 0700
    with pytest.raises(RuntimeError), tio.atomic_dir(target) as staging:
        (staging / "a.txt").write_text("half")
        raise RuntimeError("killed mid-write")
    assert (target / "a.txt").read_text() == "1"  # untouched
    with tio.atomic_dir(target) as staging:  # replaces a folder that is there
        (staging / "b.txt").write_text("2")
    assert sorted(p.name for p in target.iterdir()) == ["b.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["step_00000002"]  # no staging or trash left
    with pytest.raises(InputError, match="does not exist"), tio.atomic_dir(tmp_path / "no" / "x"):
        pass
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is a file"), tio.atomic_dir(tmp_path / "file"):
        pass


def test_discard_dir_and_remove_temporaries(tmp_path):
    (tmp_path / "old" / "sub").mkdir(parents=True)
    (tmp_path / "old" / "sub" / "x").write_text("x")
    tio.discard_dir(tmp_path / "old")
    assert list(tmp_path.iterdir()) == []
    # what killed writers leave: staging files and folders, trash; kept: other outputs' and non-hidden entries
    for name in (".a.json.k2j3.json", ".a.json.x9.json", ".step_00000004.ab.tmp", ".b.json.zz.json", "a.json", ".keep"):
        (tmp_path / name).write_text("")
    (tmp_path / ".step_00000002.cd.old" / "old").mkdir(parents=True)
    removed = tio.remove_temporaries(tmp_path, "a.json.")
    assert [p.name for p in removed] == [".a.json.k2j3.json", ".a.json.x9.json"]
    removed = tio.remove_temporaries(tmp_path, "step_")
    assert [p.name for p in removed] == [".step_00000002.cd.old", ".step_00000004.ab.tmp"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".b.json.zz.json", ".keep", "a.json"]
    assert tio.remove_temporaries(tmp_path, "[ab]") == []  # a literal prefix, not a pattern
    assert tio.remove_temporaries(tmp_path / "missing", "a.") == []
    with pytest.raises(InputError, match="non-empty prefix"):
        tio.remove_temporaries(tmp_path, "")


def test_atomic_writes_get_ordinary_file_permissions(tmp_path):
    """Outputs written through a temporary file are as readable as a plain open() would make them (not 0600)."""
    import os

    from transgrasp.core.io import atomic_write_text

    target = tmp_path / "result.json"
    atomic_write_text(target, "{}")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
