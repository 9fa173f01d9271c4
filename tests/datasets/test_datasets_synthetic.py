"""Our synthetic format: writer and reader agree, annotations match instances.png, bad folders fail clearly."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.datasets import SynthDataset, open_dataset
from transgrasp.datasets.synthetic import (
    SYNTH_CATEGORIES,
    build_coco,
    check_sample,
    decode_normals,
    encode_normals,
    merge_annotations,
    read_sample,
    sample_complete,
    write_annotations,
    write_sample,
)

H, W = 24, 32


def make_sample(seed: int) -> dict:
    """A 32x24 scene: a beaker (id 3, transparent) and a distractor box (id 7)."""
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth_gt = np.full((H, W), 0.8, np.float32)
    ids = np.zeros((H, W), np.uint16)
    ids[4:14, 3:11] = 3
    ids[15:22, 20:30] = 7
    depth_gt[ids == 3] = 0.6123
    depth_raw = depth_gt.copy()
    depth_raw[6:10, 4:8] = 0.0  # a hole on the glass
    normals = np.zeros((H, W, 3), np.float32)
    normals[..., 2] = -1.0
    tilt = np.array([0.6, 0.0, -0.8], np.float32)
    normals[ids == 3] = tilt
    normals[0, 0] = np.nan  # no GT normal here
    meta = {
        "intrinsics": {"fx": 30.0, "fy": 30.0, "cx": 15.5, "cy": 11.5, "width": W, "height": H},
        "T_world_cam": np.eye(4).tolist(),
        "scenario": "clutter",
        "seed": seed,
        "objects": [
            {"id": 3, "type": "beaker", "catalogue": "beaker_100ml", "transparent": True, "fill_fraction": 0.5},
            {"id": 7, "type": "box", "transparent": False},
            {"id": 9, "type": "test_tube", "transparent": True},  # fully occluded: no pixels
        ],
    }
    return {"rgb": rgb, "depth_raw_m": depth_raw, "depth_gt_m": depth_gt, "normals_gt": normals,
            "instance_ids": ids, "meta": meta}


def test_write_read_round_trip(tmp_path: Path) -> None:
    data = make_sample(0)
    folder = write_sample(tmp_path, "000000", **data)
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["rgb.png", "depth_raw.png", "depth_gt.png", "normals_gt.png", "instances.png", "meta.json"]
    )
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary leftovers
    s = read_sample(tmp_path, "000000")
    np.testing.assert_array_equal(s.rgb, data["rgb"])
    # 1000 units per metre: 0.6123 m is stored as 612 mm
    assert s.depth_gt_m[5, 5] == pytest.approx(0.612, abs=1e-6)
    assert s.depth_raw_m[7, 5] == 0.0
    assert np.abs(s.depth_gt_m - data["depth_gt_m"]).max() <= 0.0005 + 1e-7
    np.testing.assert_allclose(s.normals_gt[5, 5], [0.6, 0.0, -0.8], atol=1e-4)
    np.testing.assert_allclose(s.normals_gt[20, 1], [0.0, 0.0, -1.0], atol=1e-4)
    assert np.isnan(s.normals_gt[0, 0]).all()
    assert s.object_ids.tolist() == [3, 7]
    assert s.label_names == ("beaker", "distractor")
    assert s.labels.tolist() == [SYNTH_CATEGORIES.index("beaker") + 1, SYNTH_CATEGORIES.index("distractor") + 1]
    assert s.transparent.tolist() == [True, False]
    np.testing.assert_array_equal(s.masks[0], data["instance_ids"] == 3)
    assert s.boxes[0].tolist() == [3.0, 4.0, 11.0, 14.0]
    assert s.intrinsics.fx == 30.0 and s.meta["depth_scale"] == 1000.0
    assert s.transparent_mask.sum() == 80
    frame = s.to_frame("gt")
    assert frame.depth_m.shape == (H, W)


def test_normals_encoding_is_the_documented_formula() -> None:
    n = np.array([[[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]], np.float32)
    enc = encode_normals(n)
    # (n + 1) / 2 * 65535: -1 -> 0, 0 -> 32768 (32767.5 rounded half to even), 1 -> 65535
    assert enc.tolist() == [[[32768, 32768, 0], [65535, 32768, 32768]]]
    np.testing.assert_allclose(decode_normals(enc), n, atol=1e-4)
    with pytest.raises(InputError, match="unit length"):
        encode_normals(np.full((1, 1, 3), 0.3, np.float32))


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pycocotools 2.0 vs numpy 2 copy keyword
def test_coco_annotations_match_instances_png(tmp_path: Path) -> None:
    from pycocotools.coco import COCO

    for k in range(2):
        write_sample(tmp_path, f"{k:06d}", **make_sample(k))
    path = write_annotations(tmp_path, build_coco(tmp_path))
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(path))
    assert len(coco.getImgIds()) == 2
    assert [c["name"] for c in coco.loadCats(coco.getCatIds())] == list(SYNTH_CATEGORIES)
    import cv2

    for img in coco.loadImgs(coco.getImgIds()):
        assert (tmp_path / img["file_name"]).is_file()
        inst = cv2.imread(str(tmp_path / img["sample_id"] / "instances.png"), cv2.IMREAD_UNCHANGED)
        anns = coco.loadAnns(coco.getAnnIds(imgIds=img["id"]))
        assert sorted(a["object_id"] for a in anns) == [3, 7]  # id 9 is not visible: no annotation
        for a in anns:
            np.testing.assert_array_equal(coco.annToMask(a).astype(bool), inst == a["object_id"])
            assert a["iscrowd"] == 0 and a["area"] == float((inst == a["object_id"]).sum())
        beaker = next(a for a in anns if a["object_id"] == 3)
        assert beaker["bbox"] == [3.0, 4.0, 8.0, 10.0]
    ds = SynthDataset(tmp_path)
    assert ds.ids == ["000000", "000001"]
    s = ds[1]
    np.testing.assert_array_equal(s.masks[s.object_ids.tolist().index(7)], make_sample(1)["instance_ids"] == 7)
    assert isinstance(open_dataset(tmp_path), SynthDataset)


def test_same_input_gives_identical_bytes(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    for root in (a, b):
        write_sample(root, "000000", **make_sample(3))
        write_annotations(root, build_coco(root))
    for name in ["annotations.json"] + [f"000000/{f}" for f in ("rgb.png", "depth_gt.png", "normals_gt.png",
                                                                  "instances.png", "meta.json")]:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_existing_sample_needs_overwrite(tmp_path: Path) -> None:
    write_sample(tmp_path, "000000", **make_sample(0))
    with pytest.raises(InputError, match="already exists"):
        write_sample(tmp_path, "000000", **make_sample(1))
    write_sample(tmp_path, "000000", overwrite=True, **make_sample(1))
    np.testing.assert_array_equal(read_sample(tmp_path, "000000").rgb, make_sample(1)["rgb"])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_bad_writer_input_writes_nothing(tmp_path: Path) -> None:
    data = make_sample(0)
    data["instance_ids"] = data["instance_ids"].copy()
    data["instance_ids"][0, 0] = 42  # no meta object for id 42
    with pytest.raises(InputError, match=r"ids \[42\]"):
        write_sample(tmp_path, "000000", **data)
    bad_type = make_sample(0)
    bad_type["meta"]["objects"][0]["type"] = "teapot"
    with pytest.raises(InputError, match="not a category"):
        write_sample(tmp_path, "000001", **bad_type)
    with pytest.raises(InputError, match="plain folder name"):
        write_sample(tmp_path, "../escape", **make_sample(0))
    mm = make_sample(0)
    mm["depth_gt_m"] = mm["depth_gt_m"] * 1000
    with pytest.raises(InputError, match="millimetres"):
        write_sample(tmp_path, "000002", **mm)
    assert list(tmp_path.iterdir()) == []


def test_corrupted_sample_folder_is_reported(tmp_path: Path) -> None:
    write_sample(tmp_path, "000000", **make_sample(0))
    write_sample(tmp_path, "000001", **make_sample(1))
    (tmp_path / "000000" / "depth_gt.png").write_bytes(b"\x89PNG truncated")
    assert sample_complete(tmp_path, "000000")  # cheap check sees all files ...
    with pytest.raises(InputError, match=r"000000 is incomplete or corrupted: .*depth_gt.png"):
        check_sample(tmp_path, "000000")  # ... the full check decodes them
    (tmp_path / "000001" / "normals_gt.png").unlink()
    assert not sample_complete(tmp_path, "000001")
    with pytest.raises(InputError, match=r"normals_gt\.png is missing"):
        read_sample(tmp_path, "000001")


def test_missing_annotations_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no sample folders"):
        build_coco(tmp_path)
    write_sample(tmp_path, "000000", **make_sample(0))
    with pytest.raises(InputError, match="synth --merge"):
        SynthDataset(tmp_path)
    assert len(SynthDataset(tmp_path, from_folders=True)) == 1
    (tmp_path / "annotations.json").write_text(json.dumps({"images": [], "annotations": [], "categories": []}))
    with pytest.raises(InputError, match="empty annotations"):
        SynthDataset(tmp_path)
    with pytest.raises(InputError, match="expected layout"):
        SynthDataset(tmp_path / "nope")


def test_merge_shards_in_separate_folders(tmp_path: Path) -> None:
    for shard, ids in (("shard0", ["000000", "000002"]), ("shard1", ["000001"])):
        for sid in ids:
            write_sample(tmp_path / shard, sid, **make_sample(int(sid)))
        write_annotations(tmp_path / shard, build_coco(tmp_path / shard))
    merged = merge_annotations([tmp_path / "shard0" / "annotations.json", tmp_path / "shard1" / "annotations.json"],
                               tmp_path)
    assert [im["file_name"] for im in merged["images"]] == ["shard0/000000/rgb.png", "shard0/000002/rgb.png",
                                                             "shard1/000001/rgb.png"]
    assert [a["id"] for a in merged["annotations"]] == list(range(1, 7))
    ds = open_dataset(tmp_path)
    assert isinstance(ds, SynthDataset) and ds.ids == ["000000", "000002", "000001"]
    np.testing.assert_array_equal(ds[2].rgb, make_sample(1)["rgb"])
    with pytest.raises(InputError, match="appears in both"):
        merge_annotations([tmp_path / "shard0" / "annotations.json"] * 2, tmp_path)


def test_categories_are_the_labware_kinds_plus_distractor() -> None:
    from transgrasp.labware import KINDS

    assert (*KINDS, "distractor") == SYNTH_CATEGORIES


def test_ground_truth_as_instances(tmp_path: Path) -> None:
    write_sample(tmp_path, "000000", **make_sample(0))
    inst = read_sample(tmp_path, "000000").to_instances()
    assert len(inst) == 2 and inst.scores.tolist() == [1.0, 1.0]
    np.testing.assert_array_equal(inst.boxes[1], [20, 15, 30, 22])
    # edge map = each mask minus its 3x3 erosion: the 1-pixel inner border of both rectangles
    assert inst.edge_map.sum() == (2 * 10 + 2 * 8 - 4) + (2 * 7 + 2 * 10 - 4)
    assert inst.edge_map[4, 5] == 1.0 and inst.edge_map[8, 6] == 0.0


def test_meta_must_be_json(tmp_path: Path) -> None:
    data = make_sample(0)
    data["meta"]["camera"] = object()
    with pytest.raises(InputError, match="JSON-serialisable"):
        write_sample(tmp_path, "000000", **data)
    assert not list(tmp_path.iterdir())
    no_size = make_sample(0)
    del no_size["meta"]["intrinsics"]["width"]
    with pytest.raises(InputError, match="lacks"):
        write_sample(tmp_path, "000000", **no_size)
