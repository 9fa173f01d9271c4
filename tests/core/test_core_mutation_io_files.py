"""``core.io`` outside depth: atomic writes, JSON/NPY writers, output-path checks, colour images (mutation tests)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from transgrasp.core import InputError
from transgrasp.core import io as tio


# ------------------------------------------------------------------ atomic writes
def test_atomic_path_writes_beside_the_target_and_renames(tmp_path) -> None:
    target = tmp_path / "out.txt"
    with tio.atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.txt.") and tmp.suffix == ".txt"
        tmp.write_text("new")
        assert not target.exists()
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    with tio.atomic_path(tmp_path / "x", suffix=".npy") as tmp:
        assert tmp.suffix == ".npy"
        tmp.write_text("y")
    assert (tmp_path / "x").read_text() == "y"


def test_atomic_path_in_the_current_folder(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    tio.atomic_write_text("here.txt", "ok")
    assert (tmp_path / "here.txt").read_text() == "ok"


def test_atomic_path_rejections(tmp_path) -> None:
    with pytest.raises(InputError, match=r"^output folder does not exist: .*no; create it or choose another output"):
        tio.atomic_write_text(tmp_path / "no" / "x.txt", "a")
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match=r"^output .*d is a folder; give a file path \(e\.g\. inside that folder\)$"):
        tio.atomic_write_text(tmp_path / "d", "a")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_atomic_path_read_only_folder(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(tio.os, "access", lambda path, mode: False)  # as root a chmod would not stop the write
    with pytest.raises(InputError, match=r"^output folder is not writable: .*; choose another output path or fix its "
                                         r"permissions$"):
        tio.atomic_write_text(tmp_path / "x.txt", "a")
    assert list(tmp_path.iterdir()) == []


def test_atomic_writers(tmp_path) -> None:
    tio.atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    tio.atomic_write_text(tmp_path / "t.txt", "héllo")
    assert (tmp_path / "t.txt").read_text() == "héllo"
    tio.atomic_save_npy(tmp_path / "a.npy", [[1, 2], [3, 4]])
    back = np.load(tmp_path / "a.npy", allow_pickle=False)
    assert back.tolist() == [[1, 2], [3, 4]]
    tio.atomic_save_npy(tmp_path / "noext", np.arange(3.0))
    np.testing.assert_array_equal(np.load(tmp_path / "noext", allow_pickle=False), [0.0, 1.0, 2.0])
    with pytest.raises(ValueError):
        tio.atomic_save_npy(tmp_path / "o.npy", np.array([{"a": 1}], dtype=object))
    assert not (tmp_path / "o.npy").exists()


def test_atomic_save_json_layout_and_numpy_values(tmp_path) -> None:
    p = tmp_path / "r.json"
    obj = {"b": np.float32(0.5), "a": np.int64(3), "arr": np.array([1, 2]), "flag": np.bool_(True),
           "path": Path("x/y.png")}
    tio.atomic_save_json(p, obj)
    text = p.read_text()
    assert text == ('{\n  "b": 0.5,\n  "a": 3,\n  "arr": [\n    1,\n    2\n  ],\n  "flag": true,\n'
                    '  "path": "x/y.png"\n}\n')
    assert json.loads(text)["flag"] is True
    tio.atomic_save_json(p, {"x": 1}, indent=0)
    assert p.read_text() == '{\n"x": 1\n}\n'
    with pytest.raises(TypeError, match=r"^cannot serialise set to JSON$"):
        tio.atomic_save_json(p, {"s": {1, 2}})
    with pytest.raises(ValueError):
        tio.atomic_save_json(p, {"x": float("inf")})
    assert p.read_text() == '{\n"x": 1\n}\n'


# ------------------------------------------------------------------ output path checks
def test_check_output_path_for_files(tmp_path) -> None:
    assert tio.check_output_path(tmp_path / "r.json") == tmp_path / "r.json"
    assert list(tmp_path.iterdir()) == []  # creates nothing
    with pytest.raises(InputError, match=r"^--report .*sub is a folder; give a file path, e\.g\. .*sub/result\.json$"):
        (tmp_path / "sub").mkdir()
        tio.check_output_path(tmp_path / "sub", flag="--report")
    with pytest.raises(InputError, match=r"^--out .*x\.json: folder .*nope does not exist; create it or choose"):
        tio.check_output_path(tmp_path / "nope" / "x.json")
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match=r"^--out .*f/x\.json: folder .*f does not exist|is a file, not a folder"):
        tio.check_output_path(tmp_path / "f" / "x.json")


def test_check_output_path_for_folders(tmp_path) -> None:
    deep = tmp_path / "a" / "b" / "c"
    assert tio.check_output_path(deep, folder=True) == deep
    assert not (tmp_path / "a").exists()
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match=r"^--out .*file exists and is not a folder; choose a folder path$"):
        tio.check_output_path(tmp_path / "file", folder=True)
    with pytest.raises(InputError, match=r"^--runs .*file/sub: .*file is a file, not a folder; choose another path$"):
        tio.check_output_path(tmp_path / "file" / "sub", folder=True, flag="--runs")
    assert tio.check_output_path(tmp_path, folder=True) == tmp_path


def test_check_output_path_catches_unwritable_places() -> None:
    with pytest.raises(InputError,
                       match=r"^--out /proc/transgrasp_x/y: cannot write in /proc \(.*\); choose a writable"):
        tio.check_output_path("/proc/transgrasp_x/y", folder=True)


def test_ensure_output_dir_failures(tmp_path, monkeypatch) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match=r"^--out .*file exists and is not a folder"):
        tio.ensure_output_dir(tmp_path / "file")

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "mkdir", refuse)
    with pytest.raises(InputError, match=r"^cannot create --out folder .*new: Permission denied; choose a writable"):
        tio.ensure_output_dir(tmp_path / "new")


def test_ensure_output_dir(tmp_path) -> None:
    deep = tmp_path / "a" / "b"
    assert tio.ensure_output_dir(deep) == deep and deep.is_dir()
    assert tio.ensure_output_dir(deep) == deep  # exists: fine
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match=r"^--dir .*file exists and is not a folder"):
        tio.ensure_output_dir(tmp_path / "file", flag="--dir")


# ------------------------------------------------------------------ colour images
def _bgr_write(path: Path, img: np.ndarray) -> None:
    assert tio.cv2().imwrite(str(path), img)


def test_read_rgb_channel_forms(tmp_path, rng) -> None:
    bgr = rng.integers(0, 255, size=(2, 3, 3), dtype=np.uint8)
    _bgr_write(tmp_path / "c.png", bgr)
    out = tio.read_rgb(tmp_path / "c.png")
    np.testing.assert_array_equal(out, bgr[..., ::-1])
    assert out.flags.c_contiguous and out.dtype == np.uint8
    grey = np.array([[0, 128, 255]], np.uint8)
    _bgr_write(tmp_path / "g.png", grey)
    np.testing.assert_array_equal(tio.read_rgb(tmp_path / "g.png"), np.repeat(grey[..., None], 3, axis=2))
    bgra = np.concatenate([bgr, np.full((2, 3, 1), 7, np.uint8)], axis=2)
    _bgr_write(tmp_path / "a.png", bgra)
    np.testing.assert_array_equal(tio.read_rgb(tmp_path / "a.png"), bgr[..., ::-1])
    sixteen = np.array([[[0, 257, 65535]]], np.uint16)  # BGR
    _bgr_write(tmp_path / "s.png", sixteen)
    s16 = tio.read_rgb(tmp_path / "s.png")
    assert s16.dtype == np.uint8
    np.testing.assert_array_equal(s16, [[[255, 1, 0]]])  # /257, rounded, RGB
    half = np.array([[[128, 129, 0]]], np.uint16)  # 128/257 = 0.498 -> 0, 129/257 = 0.502 -> 1
    _bgr_write(tmp_path / "h.png", half)
    np.testing.assert_array_equal(tio.read_rgb(tmp_path / "h.png"), [[[0, 1, 0]]])


def test_read_rgb_rejections(tmp_path) -> None:
    with pytest.raises(InputError, match=r"^image file not found: "):
        tio.read_rgb(tmp_path / "none.png")
    (tmp_path / "bad.png").write_bytes(b"nope")
    with pytest.raises(InputError, match=r"bad\.png: cannot decode as a colour image \(is it a PNG/JPG\?\)$"):
        tio.read_rgb(tmp_path / "bad.png")
    _bgr_write(tmp_path / "f.exr", np.zeros((2, 2, 3), np.float32))
    with pytest.raises(InputError, match=r"f\.exr: a colour image must be 8- or 16-bit, got float32; save it as an "
                                         r"8-bit PNG/JPG$"):
        tio.read_rgb(tmp_path / "f.exr")


def test_write_rgb_formats_and_quality(tmp_path, rng) -> None:
    img = rng.integers(0, 255, size=(16, 16, 3), dtype=np.uint8)
    tio.write_rgb(tmp_path / "a.png", img)
    raw = tio.cv2().imread(str(tmp_path / "a.png"), tio.cv2().IMREAD_UNCHANGED)
    np.testing.assert_array_equal(raw, img[..., ::-1])  # stored as BGR
    tio.write_rgb(tmp_path / "lo.jpg", img, jpeg_quality=5)
    tio.write_rgb(tmp_path / "hi.JPEG", img, jpeg_quality=100)
    tio.write_rgb(tmp_path / "def.jpg", img)
    tio.write_rgb(tmp_path / "q95.jpg", img, jpeg_quality=95)
    assert (tmp_path / "def.jpg").read_bytes() == (tmp_path / "q95.jpg").read_bytes()  # the default is 95
    size = {n: (tmp_path / n).stat().st_size for n in ("lo.jpg", "hi.JPEG", "def.jpg")}
    assert size["lo.jpg"] < size["def.jpg"] < size["hi.JPEG"]


def test_writer_failures_name_the_file(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(tio.cv2(), "imwrite", lambda *args, **kwargs: False)  # a full disk, say
    d = np.ones((2, 2), np.float32)
    with pytest.raises(InputError, match=r"^OpenCV could not write .*d\.png$"):
        tio.write_depth_png(tmp_path / "d.png", d)
    with pytest.raises(InputError, match=r"^OpenCV could not write EXR .*d\.exr$"):
        tio.write_depth_exr(tmp_path / "d.exr", d)
    with pytest.raises(InputError, match=r"^OpenCV could not write .*c\.png$"):
        tio.write_rgb(tmp_path / "c.png", np.zeros((2, 2, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_cv2_is_imported_with_exr_enabled(monkeypatch) -> None:
    monkeypatch.delenv("OPENCV_IO_ENABLE_OPENEXR", raising=False)
    assert tio.cv2() is tio.cv2()
    assert os.environ["OPENCV_IO_ENABLE_OPENEXR"] == "1"
    monkeypatch.setenv("OPENCV_IO_ENABLE_OPENEXR", "0")
    tio.cv2()
    assert os.environ["OPENCV_IO_ENABLE_OPENEXR"] == "0"  # a user's choice is kept



def test_opencv_decoder_errors_keep_their_last_line(tmp_path, monkeypatch) -> None:
    (tmp_path / "big.png").write_bytes(b"x")
    cv = tio.cv2()

    def explode(*args, **kwargs):
        raise cv.error("OpenCV(4.x) loadsave.cpp:77: error: (-215:Assertion failed)\n  in validateInputImageSize\n"
                       "image is too large\n")

    monkeypatch.setattr(cv, "imread", explode)
    with pytest.raises(InputError, match=r"big\.png: cannot decode as a 16-bit depth image \(image is too large\)$"):
        tio.read_depth_png(tmp_path / "big.png")


def test_png_chunk_lengths_are_checked_to_the_last_chunk(tmp_path) -> None:
    good = tmp_path / "d.png"
    assert tio.cv2().imwrite(str(good), np.array([[1000, 2000]], np.uint16))
    data = good.read_bytes()
    assert data[-8:-4] == b"IEND" and data[-12:-8] == b"\x00\x00\x00\x00"
    np.testing.assert_allclose(tio.read_depth_png(good), [[1.0, 2.0]])  # a sound file passes, IEND ending exactly
    # IEND claiming 1 byte of data: runs 1 byte past the end of the file
    bad = tmp_path / "iend.png"
    bad.write_bytes(data[:-12] + (1).to_bytes(4, "big") + data[-8:])
    with pytest.raises(InputError,
                       match=r"iend\.png: cannot decode as a 16-bit depth image \(truncated or corrupt PNG\)$"):
        tio.read_depth_png(bad)
    # the first chunk (IHDR) claiming 2 GB
    huge = tmp_path / "huge.png"
    huge.write_bytes(data[:8] + (0x7FFFFFFF).to_bytes(4, "big") + data[12:])
    with pytest.raises(InputError, match=r"huge\.png: cannot decode as a colour image \(is it a PNG/JPG\?\) "
                                         r"\(truncated or corrupt PNG\)$"):
        tio.read_rgb(huge)
    # not a PNG at all: left to the decoder
    (tmp_path / "x.png").write_bytes(b"GIF89a not a png")
    with pytest.raises(InputError, match=r"x\.png: cannot decode as a 16-bit depth image$"):
        tio.read_depth_png(tmp_path / "x.png")


# ------------------------------------------------------------------ atomic folders, discarding, leftovers
def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _rmtree_fails_unless_ignored(real):
    """shutil.rmtree as on a share that refuses the removal: it raises unless told to ignore errors."""
    calls: list[Path] = []

    def rmtree(path, ignore_errors=False, onerror=None):
        calls.append(Path(path))
        if not ignore_errors:
            raise OSError(f"cannot remove {path}")
        real(path, ignore_errors=True)

    return rmtree, calls


def test_atomic_dir_stages_a_hidden_tmp_folder_beside_the_target(tmp_path) -> None:
    target = tmp_path / "out"
    with tio.atomic_dir(str(target)) as staging:  # a str is fine
        assert isinstance(staging, Path) and staging.is_dir() and list(staging.iterdir()) == []
        assert staging.parent == tmp_path and staging.name.startswith(".out.") and staging.name.endswith(".tmp")
        assert staging.stat().st_mode & 0o777 == 0o700  # mkdtemp's, until it is renamed
        (staging / "f").write_text("1")
    assert target.is_dir() and (target / "f").read_text() == "1"
    assert target.stat().st_mode & 0o7777 == 0o777 & ~_umask()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_atomic_dir_in_the_current_folder(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with tio.atomic_dir("here") as staging:
        assert staging.parent.resolve() == tmp_path.resolve()
        (staging / "f").write_text("1")
    assert (tmp_path / "here" / "f").read_text() == "1"


def test_atomic_dir_rejections_name_the_path(tmp_path) -> None:
    with pytest.raises(InputError, match=r"^output folder does not exist: .*no; create it or choose another output "
                                         r"path$"), tio.atomic_dir(tmp_path / "no" / "x"):
        pytest.fail("entered")
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(InputError, match=r"^output .*f\.txt is a file; give a folder path$"), \
            tio.atomic_dir(tmp_path / "f.txt"):
        pytest.fail("entered")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]  # nothing staged


def test_atomic_dir_replacing_moves_the_old_folder_aside_as_hidden_old(tmp_path, monkeypatch) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("old")
    kept: list[Path] = []
    monkeypatch.setattr(tio.shutil, "rmtree", lambda p, ignore_errors=False: kept.append(Path(p)))
    with tio.atomic_dir(target) as staging:
        (staging / "new.txt").write_text("new")
    assert sorted(p.name for p in target.iterdir()) == ["new.txt"]
    # the trash folder (left here: rmtree is stubbed) holds the old folder as 'old'
    (trash,) = kept
    assert trash.parent == tmp_path and trash.name.startswith(".out.") and trash.name.endswith(".old")
    assert sorted(p.name for p in trash.iterdir()) == ["old"] and (trash / "old" / "old.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out", trash.name])


def test_atomic_dir_survives_a_failing_cleanup(tmp_path, monkeypatch) -> None:
    rmtree, calls = _rmtree_fails_unless_ignored(tio.shutil.rmtree)
    monkeypatch.setattr(tio.shutil, "rmtree", rmtree)
    target = tmp_path / "out"
    target.mkdir()
    with tio.atomic_dir(target) as staging:  # replacing: the trash removal must not fail the write
        (staging / "a").write_text("a")
    assert (target / "a").read_text() == "a" and len(calls) == 1
    with pytest.raises(RuntimeError, match=r"^boom$"), tio.atomic_dir(target) as staging:
        staging_seen = staging
        raise RuntimeError("boom")  # the removal of the staged folder must not hide this error
    assert not staging_seen.exists() and calls[-1] == staging_seen
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_discard_dir_renames_to_hidden_old_then_removes(tmp_path, monkeypatch) -> None:
    (tmp_path / "gone" / "sub").mkdir(parents=True)
    (tmp_path / "gone" / "sub" / "x").write_text("x")
    (tmp_path / "other").mkdir()
    kept: list[Path] = []
    monkeypatch.setattr(tio.shutil, "rmtree", lambda p, ignore_errors=False: kept.append(Path(p)))
    tio.discard_dir(str(tmp_path / "gone"))
    (trash,) = kept
    assert trash.parent == tmp_path and trash.name.startswith(".gone.") and trash.name.endswith(".old")
    assert sorted(p.name for p in trash.iterdir()) == ["old"] and (trash / "old" / "sub" / "x").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([trash.name, "other"])


def test_discard_dir_survives_a_failing_removal(tmp_path, monkeypatch) -> None:
    rmtree, calls = _rmtree_fails_unless_ignored(tio.shutil.rmtree)
    monkeypatch.setattr(tio.shutil, "rmtree", rmtree)
    (tmp_path / "gone").mkdir()
    tio.discard_dir(tmp_path / "gone")
    assert len(calls) == 1 and list(tmp_path.iterdir()) == []


def test_remove_temporaries_of_one_output(tmp_path) -> None:
    for name in (".r.json.1.json", ".r.json.2.json", ".r.jsonx", "r.json", ".s.json.1.json", ".R.json.3.json"):
        (tmp_path / name).write_text("")
    (tmp_path / ".r.json.d.tmp" / "sub").mkdir(parents=True)
    (tmp_path / ".r.json.d.tmp" / "sub" / "f").write_text("")
    removed = tio.remove_temporaries(str(tmp_path), "r.json.")
    assert removed == [tmp_path / ".r.json.1.json", tmp_path / ".r.json.2.json", tmp_path / ".r.json.d.tmp"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".R.json.3.json", ".r.jsonx", ".s.json.1.json", "r.json"]
    assert tio.remove_temporaries(tmp_path, "r.json.") == []  # nothing left: an empty list


def test_remove_temporaries_unlinks_a_link_to_a_folder_and_keeps_its_target(tmp_path) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "keep").write_text("k")
    (tmp_path / ".o.lnk").symlink_to(tmp_path / "data", target_is_directory=True)
    (tmp_path / ".o.dead").symlink_to(tmp_path / "nowhere")  # a dangling link goes too
    assert tio.remove_temporaries(tmp_path, "o.") == [tmp_path / ".o.dead", tmp_path / ".o.lnk"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"] and (tmp_path / "data" / "keep").read_text() == "k"


def test_remove_temporaries_tolerates_entries_that_vanish_or_resist(tmp_path, monkeypatch) -> None:
    (tmp_path / ".o.dir").mkdir()
    (tmp_path / ".o.file").write_text("")
    listed = sorted(tmp_path.glob(".o.*"))
    (tmp_path / ".o.file").unlink()  # removed by someone else between the listing and the removal
    real_glob = Path.glob
    monkeypatch.setattr(Path, "glob",
                        lambda self, pattern: iter(listed) if self == tmp_path else real_glob(self, pattern))
    rmtree, calls = _rmtree_fails_unless_ignored(tio.shutil.rmtree)
    monkeypatch.setattr(tio.shutil, "rmtree", rmtree)
    assert tio.remove_temporaries(tmp_path, "o.") == listed
    assert calls == [tmp_path / ".o.dir"] and list(tmp_path.iterdir()) == []


def test_remove_temporaries_rejections(tmp_path) -> None:
    (tmp_path / ".x").write_text("")
    with pytest.raises(InputError, match=r"^remove_temporaries needs a non-empty prefix \(it would match every hidden "
                                         r"entry\)$"):
        tio.remove_temporaries(tmp_path, "")
    (tmp_path / "f").write_text("")
    assert tio.remove_temporaries(tmp_path / "f", "x") == []  # a file is not a folder: nothing to do
    assert tio.remove_temporaries(tmp_path / "none", "x") == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [".x", "f"]
