"""Each public-dataset reader on a tiny fixture folder written in that dataset's layout."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import write_depth_exr, write_rgb
from transgrasp.datasets import (
    ClearGraspRealDataset,
    ClearGraspSyntheticDataset,
    CocoDataset,
    GraspNetDataset,
    Trans10KDataset,
    TransCGDataset,
    detect_kind,
    open_dataset,
)
from transgrasp.datasets.coco import mask_to_rle

H, W = 24, 32
rng = np.random.default_rng(0)


def rgb_image(h: int = H, w: int = W) -> np.ndarray:
    return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)


def two_blobs(h: int = H, w: int = W) -> np.ndarray:
    m = np.zeros((h, w), np.uint8)
    m[2:8, 2:9] = 255
    m[12:20, 15:27] = 255
    return m


# ---------------------------------------------------------------- COCO
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_coco_polygons_and_rle(tmp_path: Path) -> None:
    from pycocotools.coco import COCO

    write_rgb(tmp_path / "a.png", rgb_image())
    write_rgb(tmp_path / "b.png", rgb_image())
    square = np.zeros((H, W), bool)
    square[5:15, 6:20] = True
    from pycocotools import mask as mask_utils

    uncompressed = {"size": [H, W], "counts": [int(c) for c in _runs(square)]}
    data = {
        "images": [{"id": 1, "file_name": "a.png", "width": W, "height": H},
                   {"id": 2, "file_name": "b.png", "width": W, "height": H}],
        "annotations": [
            {"id": 1, "image_id": 1, "category_id": 5, "segmentation": [[2, 2, 12, 2, 12, 10, 2, 10]],
             "area": 80, "bbox": [2, 2, 10, 8], "iscrowd": 0},
            {"id": 2, "image_id": 1, "category_id": 6, "segmentation": mask_to_rle(square), "area": 140,
             "bbox": [6, 5, 14, 10], "iscrowd": 0},
            {"id": 3, "image_id": 2, "category_id": 5, "segmentation": uncompressed, "area": 140,
             "bbox": [6, 5, 14, 10], "iscrowd": 1},
        ],
        "categories": [{"id": 5, "name": "cup"}, {"id": 6, "name": "bottle"}],
    }
    ann_path = tmp_path / "instances.json"
    ann_path.write_text(json.dumps(data))
    ds = CocoDataset(ann_path)
    assert len(ds) == 2 and ds.categories == {5: "cup", 6: "bottle"} and ds.ids == ["a", "b"]
    s = ds[0]
    coco = COCO()
    coco.dataset = data
    coco.createIndex()
    for k, ann in enumerate(coco.loadAnns(coco.getAnnIds(imgIds=1))):
        np.testing.assert_array_equal(s.masks[k], coco.annToMask(ann).astype(bool))
    np.testing.assert_array_equal(s.masks[1], square)
    assert s.label_names == ("cup", "bottle") and s.labels.tolist() == [5, 6]
    assert 70 <= s.masks[0].sum() <= 130  # the 10x8 polygon, rasterised by pycocotools
    t = ds[1]
    np.testing.assert_array_equal(t.masks[0], square)
    assert t.iscrowd.tolist() == [True]
    assert mask_utils.area(mask_to_rle(square)) == 140
    assert detect_kind(ann_path) == "coco"


def _runs(mask: np.ndarray) -> list[int]:
    """Uncompressed COCO RLE counts (column-major, starting with a background run)."""
    flat = mask.flatten(order="F").astype(np.int8)
    change = np.flatnonzero(np.diff(np.concatenate([[0], flat, [1 - flat[-1]]])))
    return np.diff(np.concatenate([[0], change])).tolist()


def test_coco_bad_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="expected layout"):
        CocoDataset(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="corrupted"):
        CocoDataset(tmp_path / "x.json")
    (tmp_path / "y.json").write_text(json.dumps({"images": [], "annotations": [], "categories": [{"id": 1}]}))
    with pytest.raises(InputError, match="empty annotations"):
        CocoDataset(tmp_path / "y.json")


# ------------------------------------------------------------- Trans10K
def test_trans10k_things_and_stuff_become_instances(tmp_path: Path) -> None:
    for split_dir in (tmp_path / "train", tmp_path / "validation" / "easy", tmp_path / "validation" / "hard"):
        (split_dir / "images").mkdir(parents=True)
        (split_dir / "masks").mkdir(parents=True)
        mask = np.zeros((H, W, 3), np.uint8)
        mask[two_blobs() > 0] = (255, 0, 0)  # two "things" (red)
        mask[20:24, 0:10] = (255, 255, 255)  # one "stuff" region (white)
        mask[0, 31] = (250, 10, 5)  # anti-aliased red snaps to things
        write_rgb(split_dir / "images" / "1.jpg", rgb_image())
        write_rgb(split_dir / "masks" / "1_mask.png", mask)
    ds = Trans10KDataset(tmp_path, "train")
    assert ds.categories == {1: "things", 2: "stuff"} and ds.ids == ["train/1"]
    s = ds[0]
    assert s.label_names == ("things", "things", "things", "stuff")
    areas = s.masks.reshape(len(s), -1).sum(1).tolist()
    assert areas == [96, 42, 1, 40]  # components, largest first within a class
    assert s.transparent.all() and s.depth_gt_m is None
    val = Trans10KDataset(tmp_path, "validation")
    assert val.ids == ["validation/easy/1", "validation/hard/1"]
    assert len(Trans10KDataset(tmp_path, "validation", difficulty="hard")) == 1
    assert detect_kind(tmp_path) == "trans10k"
    (tmp_path / "train" / "masks" / "1_mask.png").unlink()
    with pytest.raises(InputError, match="has no mask"):
        Trans10KDataset(tmp_path, "train")
    with pytest.raises(InputError, match="expected layout"):
        Trans10KDataset(tmp_path, "test")


# ------------------------------------------------------------ ClearGrasp
def test_cleargrasp_real(tmp_path: Path) -> None:
    folder = tmp_path / "real-test" / "d435"
    folder.mkdir(parents=True)
    (folder / "camera_intrinsics.yaml").write_text(
        yaml.safe_dump({"camera_name": "D435", "xres": 1280, "yres": 720, "fx": 921, "fy": 921, "cx": 642, "cy": 359})
    )
    h, w = 18, 32  # 1280x720 / 40
    raw = np.full((h, w), 0.5, np.float32)
    raw[3:6, 3:6] = 0.0
    gt = np.full((h, w), 0.55, np.float32)
    for key in ("000000000", "000000001"):
        write_rgb(folder / f"{key}-transparent-rgb-img.jpg", rgb_image(h, w))
        write_depth_exr(folder / f"{key}-transparent-depth-img.exr", raw)
        write_depth_exr(folder / f"{key}-opaque-depth-img.exr", gt)
        cv2.imwrite(str(folder / f"{key}-mask.png"), two_blobs(h, w))
    ds = ClearGraspRealDataset(tmp_path)
    assert ds.ids == ["real-test/d435/000000000", "real-test/d435/000000001"]
    s = ds[0]
    assert s.depth_raw_m[4, 4] == 0.0 and s.depth_raw_m[0, 0] == pytest.approx(0.5)
    assert s.depth_gt_m[0, 0] == pytest.approx(0.55)
    assert len(s) == 2 and s.transparent.all()
    # intrinsics of 1280x720 rescaled to the 32x18 images: fx * 1/40, c -> (c + 0.5) / 40 - 0.5
    assert s.intrinsics.fx == pytest.approx(921 / 40)
    assert s.intrinsics.cx == pytest.approx((642 + 0.5) / 40 - 0.5)
    assert s.intrinsics.cy == pytest.approx((359 + 0.5) / 40 - 0.5)
    assert detect_kind(tmp_path) == "cleargrasp-real"
    (folder / "000000001-opaque-depth-img.exr").unlink()
    with pytest.raises(InputError, match=r"opaque-depth-img\.exr"):
        ds[1]


def test_cleargrasp_synthetic(tmp_path: Path) -> None:
    folder = tmp_path / "cup-with-waves-train"
    for sub in ("rgb-imgs", "depth-imgs-rectified", "segmentation-masks", "json-files", "variant-masks"):
        (folder / sub).mkdir(parents=True)
    h, w = 18, 32
    gt = np.full((h, w), 0.7, np.float32)
    seg = two_blobs(h, w)
    variant = np.zeros((h, w), np.float32)
    variant[2:8, 2:9] = 100.0
    variant[12:20, 15:27] = 101.0
    info = {"variants": {"masks_and_poses_by_pixel_value": {"100": {}, "101": {}}},
            "image": {"width_px": 1920, "height_px": 1080},
            "camera": {"field_of_view": {"x_axis_rads": 2 * np.arctan(0.5), "y_axis_rads": 2 * np.arctan(0.5)}}}
    write_rgb(folder / "rgb-imgs" / "000000000-rgb.jpg", rgb_image(h, w))
    write_depth_exr(folder / "depth-imgs-rectified" / "000000000-depth-rectified.exr", gt)
    cv2.imwrite(str(folder / "segmentation-masks" / "000000000-segmentation-mask.png"), seg)
    (folder / "json-files" / "000000000-masks.json").write_text(json.dumps(info))
    cv2.imwrite(str(folder / "variant-masks" / "000000000-variantMasks.exr"), variant)
    s = ClearGraspSyntheticDataset(tmp_path)[0]
    assert s.object_ids.tolist() == [100, 101]
    np.testing.assert_array_equal(s.masks[0], variant == 100)
    # fov_x = 2 atan(0.5) at 1920 px: fx = 960 / 0.5 = 1920, scaled to 32 px wide: 32
    assert s.intrinsics.fx == pytest.approx(32.0) and s.intrinsics.fy == pytest.approx(18.0)
    assert s.intrinsics.cx == pytest.approx(15.5) and s.intrinsics.cy == pytest.approx(8.5)
    assert s.depth_gt_m[0, 0] == pytest.approx(0.7)
    # raw depth of a synthetic frame = GT with the transparent pixels removed
    assert s.depth_raw_m[3, 3] == 0.0 and s.depth_raw_m[0, 0] == pytest.approx(0.7)
    assert detect_kind(tmp_path) == "cleargrasp-synthetic"
    with pytest.raises(InputError, match="rgb-imgs"):
        ClearGraspSyntheticDataset(tmp_path / "cup-with-waves-train" / "json-files")


# --------------------------------------------------------------- TransCG
def test_transcg(tmp_path: Path) -> None:
    (tmp_path / "camera_intrinsics").mkdir()
    K = np.array([[910.0, 0, 639.5], [0, 910.0, 359.5], [0, 0, 1]])
    np.save(tmp_path / "camera_intrinsics" / "camIntrinsics-D435.npy", K)
    np.save(tmp_path / "camera_intrinsics" / "camIntrinsics-L515.npy", K)
    (tmp_path / "metadata.json").write_text(json.dumps({"total_scenes": 2, "perspective_num": 240, "train": [1],
                                                        "test": [2], "train_samples": 2, "test_samples": 1}))
    h, w = 18, 32
    for scene, split, persp in ((1, "train", [0, 3]), (2, "test", [0])):
        sdir = tmp_path / f"scene{scene}"
        sdir.mkdir()
        (sdir / "metadata.json").write_text(json.dumps({"type": "cluttered", "split": split,
                                                        "D435_valid_perspective_list": persp,
                                                        "L515_valid_perspective_list": persp[:1]}))
        for p in persp:
            pdir = sdir / str(p)
            pdir.mkdir()
            for c in (1, 2):
                write_rgb(pdir / f"rgb{c}.png", rgb_image(h, w))
                depth_mm = np.full((h, w), 612, np.uint16)
                depth_mm[2:8, 2:9] = 0  # a hole on the glass
                cv2.imwrite(str(pdir / f"depth{c}.png"), depth_mm)
                cv2.imwrite(str(pdir / f"depth{c}-gt.png"), np.full((h, w), 598, np.uint16))
                cv2.imwrite(str(pdir / f"depth{c}-gt-mask.png"), two_blobs(h, w))
    ds = TransCGDataset(tmp_path, "train")
    assert ds.ids == ["scene1/0/D435", "scene1/3/D435", "scene1/0/L515"]
    s = ds[0]
    assert s.depth_raw_m[0, 0] == pytest.approx(0.612) and s.depth_raw_m[3, 3] == 0.0
    assert s.depth_gt_m[3, 3] == pytest.approx(0.598)
    assert len(s) == 2
    assert s.intrinsics == CameraIntrinsics.from_K(K, 1280, 720).scaled(32, 18)
    assert s.intrinsics.fx == pytest.approx(910 / 40)
    assert len(TransCGDataset(tmp_path, "test", camera="D435")) == 1
    assert detect_kind(tmp_path) == "transcg"
    (tmp_path / "scene1" / "0" / "rgb2.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match="cannot decode"):
        ds[2]
    (tmp_path / "scene1" / "3" / "depth1-gt.png").unlink()
    with pytest.raises(InputError, match=r"depth1-gt\.png"):
        ds[1]
    (tmp_path / "camera_intrinsics" / "camIntrinsics-L515.npy").unlink()
    with pytest.raises(InputError, match=r"camIntrinsics-L515\.npy"):
        TransCGDataset(tmp_path, "train")


# -------------------------------------------------------------- GraspNet
def test_graspnet(tmp_path: Path) -> None:
    from scipy.io import savemat

    cam = tmp_path / "scenes" / "scene_0101" / "realsense"
    for sub in ("rgb", "depth", "label", "meta"):
        (cam / sub).mkdir(parents=True)
    label = np.zeros((H, W), np.uint8)
    label[2:8, 2:9] = 3  # object index 2
    label[12:20, 15:27] = 8  # object index 7
    depth = np.full((H, W), 1200, np.uint16)  # factor_depth 2000 units per metre -> 0.6 m
    poses = np.zeros((3, 4, 2))
    poses[:, :3, 0] = np.eye(3)
    poses[:, 3, 0] = (0.1, 0.0, 0.6)
    poses[:, :3, 1] = np.eye(3)
    K = np.array([[30.0, 0, 15.5], [0, 30.0, 11.5], [0, 0, 1]])
    write_rgb(cam / "rgb" / "0000.png", rgb_image())
    cv2.imwrite(str(cam / "depth" / "0000.png"), depth)
    cv2.imwrite(str(cam / "label" / "0000.png"), label)
    savemat(str(cam / "meta" / "0000.mat"), {"intrinsic_matrix": K, "factor_depth": np.array([[2000.0]]),
                                             "cls_indexes": np.array([[3, 8]]), "poses": poses})
    ds = GraspNetDataset(tmp_path, split="test")
    assert ds.ids == ["scene_0101/realsense/0000"]
    s = ds[0]
    assert s.depth_raw_m[0, 0] == pytest.approx(0.6)
    assert s.labels.tolist() == [3, 8] and s.object_ids.tolist() == [2, 7]
    assert s.label_names == ("object_002", "object_007") and not s.transparent.any()
    np.testing.assert_allclose(s.meta["T_cam_obj"][2][:3, 3], [0.1, 0.0, 0.6])
    assert s.intrinsics.fx == 30.0 and s.intrinsics.shape == (H, W)
    assert detect_kind(tmp_path) == "graspnet"
    with pytest.raises(InputError, match="no realsense frames"):
        GraspNetDataset(tmp_path, split="train")
    with pytest.raises(InputError, match="scene 5"):
        GraspNetDataset(tmp_path, scene_ids=[5])
    (cam / "meta" / "0000.mat").write_bytes(b"garbage")
    with pytest.raises(InputError, match=r"0000\.mat"):
        ds[0]


def test_unknown_layout_names_the_options(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot tell which dataset"):
        open_dataset(tmp_path)
    with pytest.raises(InputError, match="unknown dataset kind"):
        open_dataset(tmp_path, kind="kitti")
