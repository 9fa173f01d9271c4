"""End-to-end: generate tiny datasets and check the contract other tools rely on."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from transgrasp.cli import main
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, read_depth_png
from transgrasp.synth.config import SynthConfig
from transgrasp.synth.runner import parse_shard, run_synth, shard_indices

RES = (80, 60)


def _cfg() -> SynthConfig:
    cfg = SynthConfig()
    cfg.render.spp = 4
    cfg.render.max_depth = 8
    cfg.scene.clutter_vessels = (3, 3)
    cfg.scene.clutter_distractors = (1, 1)
    cfg.scene.texture_size = 64
    # opaque extras (foot rings, caps, marks) belong to a vessel's instance but not to its glass mesh,
    # against which the depth test below checks the ground truth; tests/synth/test_synth_lab.py covers them
    cfg.scene.base_probability = cfg.scene.cap_probability = cfg.scene.graduation_probability = 0.0
    return cfg


def _run(out: Path, n: int, **kw) -> object:
    return run_synth(_cfg(), out, n_scenes=n, seed=7, scenario="clutter", width=RES[0], height=RES[1], **kw)


def _digest(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "ds"
    _run(out, 2)
    return out


def _ray_mesh_planar_depth(vertices: np.ndarray, faces: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Nearest ray-triangle hit (Möller–Trumbore, rays from the origin) -> planar z, NaN for a miss."""
    tri = vertices[faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(dirs[:, None, :], e2[None])
    det = np.einsum("fk,rfk->rf", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = -tri[:, 0]
    u = np.einsum("fk,rfk->rf", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("rk,fk->rf", dirs, q) * inv
    t = np.einsum("fk,fk->f", e2, q)[None] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
    t = np.where(hit, t, np.inf).min(axis=1)
    return np.where(np.isfinite(t), t * dirs[:, 2], np.nan)


def test_coco_annotations_load_and_masks_equal_instance_regions(dataset: Path) -> None:
    from pycocotools.coco import COCO

    coco = COCO(str(dataset / "annotations.json"))
    assert len(coco.getImgIds()) == 2 and len(coco.getAnnIds()) > 0
    for img in coco.loadImgs(coco.getImgIds()):
        ids = cv2().imread(str(dataset / Path(img["file_name"]).parent / "instances.png"), cv2().IMREAD_UNCHANGED)
        meta = json.loads((dataset / Path(img["file_name"]).parent / "meta.json").read_text())
        anns = coco.loadAnns(coco.getAnnIds(imgIds=img["id"]))
        assert {a["object_id"] for a in anns} == set(np.unique(ids).tolist()) - {0}
        for ann in anns:
            assert np.array_equal(coco.annToMask(ann).astype(bool), ids == ann["object_id"])
            obj = next(o for o in meta["objects"] if o["id"] == ann["object_id"])
            assert ann["transparent"] == obj["transparent"]
        assert {"intrinsics", "depth_scale", "T_world_cam", "scenario", "seed", "objects"} <= set(meta)
        for key in ("id", "type", "catalogue_name", "dims", "fill_fraction", "liquid", "T_world_obj", "mass_kg",
                    "com_obj", "transparent"):
            assert all(key in o for o in meta["objects"])


def test_depth_gt_on_vessels_equals_ray_mesh_distance(dataset: Path) -> None:
    from transgrasp.labware.vessel import Vessel

    checked = 0
    for folder in sorted(p for p in dataset.iterdir() if p.is_dir()):
        meta = json.loads((folder / "meta.json").read_text())
        depth = read_depth_png(folder / "depth_gt.png", meta["depth_scale"])
        ids = cv2().imread(str(folder / "instances.png"), cv2().IMREAD_UNCHANGED)
        intr = meta["intrinsics"]
        T_world_cam = np.asarray(meta["T_world_cam"])
        for obj in meta["objects"]:
            if not obj["transparent"]:
                continue
            vs, us = np.nonzero(ids == obj["id"])
            if len(us) == 0:
                continue
            vessel = Vessel.from_dict(obj["vessel"])
            mesh = vessel.glass_mesh()
            if obj["liquid"] is not None:  # seen through the open top, the liquid surface comes first
                mesh = trimesh.util.concatenate([mesh, vessel.liquid_mesh(obj["fill_fraction"])])
            T_cam_obj = np.linalg.inv(T_world_cam) @ np.asarray(obj["T_world_obj"])
            verts = mesh.vertices @ T_cam_obj[:3, :3].T + T_cam_obj[:3, 3]
            dirs = np.stack([(us - intr["cx"]) / intr["fx"], (vs - intr["cy"]) / intr["fy"], np.ones(len(us))], 1)
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            z = _ray_mesh_planar_depth(verts, np.asarray(mesh.faces), dirs)
            assert np.isfinite(z).mean() > 0.98
            err = np.abs(z - depth[vs, us])[np.isfinite(z)]
            assert np.quantile(err, 0.98) < 0.002, f"{folder.name} object {obj['id']}: {np.quantile(err, 0.98)}"
            checked += 1
    assert checked >= 2


def test_same_seed_same_bytes_and_first_sample_alone(dataset: Path, tmp_path: Path) -> None:
    _run(tmp_path / "one", 1)
    first = sorted(p for p in dataset.iterdir() if p.is_dir())[0]
    assert _digest(tmp_path / "one" / first.name) == _digest(first)


def test_resume_skips_and_corruption_is_detected(dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    before = {p.name: _digest(p) for p in copy.iterdir() if p.is_dir()}
    ann_stat = (copy / "annotations.json").stat().st_mtime_ns
    summary = _run(copy, 2)
    assert summary.generated == [] and len(summary.skipped) == 2
    assert {p.name: _digest(p) for p in copy.iterdir() if p.is_dir()} == before
    assert (copy / "annotations.json").stat().st_mtime_ns == ann_stat  # a finished run touches nothing
    victim = sorted(before)[1]
    (copy / victim / "depth_gt.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match="corrupted"):
        _run(copy, 2)
    assert (copy / victim / "depth_gt.png").read_bytes() == b"not a png"  # nothing touched
    summary = _run(copy, 2, redo_corrupted=True)
    assert summary.redone == [victim]
    assert _digest(copy / victim) == before[victim]
    with pytest.raises(InputError, match="other settings"):
        run_synth(_cfg(), copy, n_scenes=2, seed=7, scenario="single", width=RES[0], height=RES[1])


def test_shards_partition_the_indices() -> None:
    parts = [shard_indices(10, (i, 3)) for i in range(3)]
    assert sorted(i for part in parts for i in part) == list(range(10))
    assert parse_shard("2/3") == (2, 3)
    for bad in ("3/2", "1/0", "x/2", "1"):
        with pytest.raises(InputError, match="shard"):
            parse_shard(bad)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--resolution", "0x480"], "resolution"),
        (["--shard", "3/2"], "shard"),
        (["--scenes", "0"], "scenes"),
    ],
)
def test_cli_bad_input_is_a_clear_error_and_writes_nothing(tmp_path: Path, capsys, args, message) -> None:
    out = tmp_path / "bad"
    assert main(["synth", "--out", str(out), "--scenes", "1", *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_cli_unwritable_out_is_a_clear_error(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["synth", "--out", str(blocker / "sub"), "--scenes", "1", "--resolution", "80x60"]) == 2
    err = capsys.readouterr().err
    assert "not a folder" in err or "output folder" in err
    assert main(["synth", "--out", "/proc/transgrasp_synth", "--scenes", "1", "--resolution", "80x60"]) == 2


def test_merge_and_show(dataset: Path, tmp_path: Path) -> None:
    from pycocotools.coco import COCO

    a, b = tmp_path / "a", tmp_path / "b"
    shutil.copytree(dataset, a)
    _run(b, 3, shard=(2, 3))  # only index 2
    assert main(["synth", "--merge", str(a), str(b), "--out", str(tmp_path)]) == 0
    coco = COCO(str(tmp_path / "annotations.json"))
    names = sorted(im["file_name"] for im in coco.loadImgs(coco.getImgIds()))
    assert names == ["a/s7_000000/rgb.png", "a/s7_000001/rgb.png", "b/s7_000002/rgb.png"]
    png = tmp_path / "m.png"
    assert main(["show", str(dataset), "--out", str(png)]) == 0
    img = cv2().imread(str(png))
    assert img.shape == (2 * RES[1], 3 * RES[0], 3)
