"""Detection metrics against hand-computed values and against pycocotools itself."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.instances import Instances
from transgrasp.datasets import Sample, boxes_from_masks
from transgrasp.evaluation.det_metrics import (
    boundary_f,
    boundary_iou,
    coco_ap,
    evaluate_detections,
    gt_to_coco,
    mask_to_boundary,
    seg2bmap,
)

H, W = 24, 32  # diagonal 40 px: Boundary IoU d = round(0.8) = 1; Boundary F radius = ceil(0.32) = 1


def square(r0: int, c0: int, h: int, w: int, shape: tuple[int, int] = (H, W)) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[r0 : r0 + h, c0 : c0 + w] = True
    return m


def gt_sample(masks: list[np.ndarray], labels: list[int] | None = None, sid: str = "s") -> Sample:
    labels = labels or [1] * len(masks)
    shape = masks[0].shape if masks else (H, W)
    return Sample(sample_id=sid, rgb=np.zeros((*shape, 3), np.uint8), depth_raw_m=None, depth_gt_m=None,
                  normals_gt=None, intrinsics=None, masks=np.array(masks).reshape(len(masks), *shape),
                  labels=labels, object_ids=list(range(1, len(masks) + 1)), label_names=["vessel"] * len(masks),
                  transparent=[True] * len(masks))


def dets(masks: list[np.ndarray], scores: list[float], labels: list[int] | None = None) -> Instances:
    m = np.array(masks).reshape(len(masks), H, W)
    return Instances(boxes_from_masks(m), labels or [1] * len(masks), scores, m, np.zeros((H, W), np.float32))


# ------------------------------------------------------------ boundaries
def test_boundary_band_width_follows_the_diagonal() -> None:
    band = mask_to_boundary(square(5, 5, 10, 10))
    assert band.sum() == 36  # d = 1: the 1-pixel inner ring, 100 - 8*8
    big = np.zeros((100, 100), bool)
    big[40:60, 40:60] = True
    assert mask_to_boundary(big).sum() == 400 - 14 * 14  # diag 141.4 -> d = round(2.83) = 3
    assert mask_to_boundary(big, dilation_ratio=0.001).sum() == 400 - 18 * 18  # d = max(1, round(0.14)) = 1
    full = np.ones((H, W), bool)
    assert mask_to_boundary(full).sum() == H * W - (H - 2) * (W - 2)  # the image border counts as outside


def test_boundary_iou_hand_value() -> None:
    gt = square(4, 4, 12, 12)
    dt = square(4, 4, 12, 11)
    # rings: GT 44 px, DT 42 px, shared: top+bottom rows over 11 columns (22) + left column inside (10) = 32
    assert boundary_iou(gt, dt) == pytest.approx(32 / 54)
    assert boundary_iou(gt, gt) == 1.0


def test_seg2bmap_marks_4k_pixels_for_a_k_square() -> None:
    assert seg2bmap(square(5, 5, 8, 8)).sum() == 32


def test_boundary_f_hand_values() -> None:
    gt = square(3, 3, 8, 8)
    assert boundary_f(gt, gt) == (1.0, 1.0, 1.0)
    assert boundary_f(square(3, 4, 8, 8), gt)[0] == pytest.approx(1.0)  # 1 px shift is within the 1 px radius
    blob = square(15, 20, 4, 4)  # far from the square: 16 unmatched predicted boundary pixels
    f, p, r = boundary_f(gt | blob, gt)
    assert (p, r) == (pytest.approx(32 / 48), 1.0)
    assert f == pytest.approx(0.8)
    assert boundary_f(np.zeros((H, W), bool), gt) == (0.0, 1.0, 0.0)
    with pytest.raises(InputError, match="one size"):
        boundary_f(gt, gt[:10])


# ------------------------------------------------------------------- AP
def test_ap_perfect_and_partial_hand_values() -> None:
    gt = square(4, 4, 12, 12)
    perfect = evaluate_detections([gt_sample([gt])], [dets([gt], [0.9])])
    assert perfect["ap_box"] == perfect["ap_mask"] == perfect["boundary_iou_ap"] == pytest.approx(100.0)
    assert perfect["boundary_f"] == pytest.approx(100.0)
    # one column short: mask and box IoU 132/144 = 0.917 pass 9 of the 10 thresholds 0.50..0.95;
    # min(mask IoU, boundary IoU 32/54 = 0.593) passes only 0.50 and 0.55
    r = evaluate_detections([gt_sample([gt])], [dets([square(4, 4, 12, 11)], [0.9])])
    assert r["ap_mask"] == pytest.approx(90.0)
    assert r["ap_box"] == pytest.approx(90.0)
    assert r["boundary_iou_ap"] == pytest.approx(20.0)
    assert r["n_matched"] == 1


def test_ap_with_a_miss_and_a_false_positive() -> None:
    a, b = square(2, 2, 8, 8), square(12, 16, 8, 10)
    samples = [gt_sample([a], sid="1"), gt_sample([b], sid="2")]
    # image 1: exact hit (0.9); image 2: a detection far from its GT (0.8) -> recall 0.5 at precision 1,
    # COCO's 101-point interpolation: recall thresholds 0.00..0.50 (51 of 101) have precision 1
    r = evaluate_detections(samples, [dets([a], [0.9]), dets([square(0, 0, 5, 5)], [0.8])])
    assert r["ap_mask"] == pytest.approx(100 * 51 / 101)
    assert r["boundary_f"] == pytest.approx(100.0)  # the matched pair is exact ...
    assert r["boundary_f_all_gt"] == pytest.approx(50.0)  # ... and the missed GT counts 0 here


def test_ap_mask_equals_pycocotools_on_the_same_detections() -> None:
    from pycocotools import mask as mask_utils
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    rng = np.random.default_rng(3)
    samples, detections = [], []
    for k in range(4):
        gts = [square(int(rng.integers(0, 8)), int(rng.integers(0, 10)), int(rng.integers(4, 12)),
                      int(rng.integers(4, 14))) for _ in range(2)]
        samples.append(gt_sample(gts, labels=[1, 2], sid=str(k)))
        noisy = [np.roll(g, (int(rng.integers(-2, 3)), int(rng.integers(-2, 3))), axis=(0, 1)) for g in gts]
        detections.append(dets([*noisy, square(0, 0, 3, 3)], [0.9, 0.7, 0.3], labels=[1, 2, 1]))
    ours = evaluate_detections(samples, detections)

    # independent construction straight through pycocotools
    gt = {"images": [], "annotations": [], "categories": [{"id": 1}, {"id": 2}]}
    res = []
    for i, (s, d) in enumerate(zip(samples, detections), start=1):
        gt["images"].append({"id": i, "height": H, "width": W})
        for m, lab in zip(s.masks, s.labels):
            rle = mask_utils.encode(np.asfortranarray(m.astype(np.uint8)))
            gt["annotations"].append({"id": len(gt["annotations"]) + 1, "image_id": i, "category_id": int(lab),
                                      "segmentation": rle, "area": float(m.sum()), "iscrowd": 0,
                                      "bbox": list(mask_utils.toBbox(rle))})
        for m, lab, sc in zip(d.masks, d.labels, d.scores):
            res.append({"image_id": i, "category_id": int(lab), "score": float(sc),
                        "segmentation": mask_utils.encode(np.asfortranarray(m.astype(np.uint8)))})
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt = COCO()
        coco_gt.dataset = gt
        coco_gt.createIndex()
        ev = COCOeval(coco_gt, coco_gt.loadRes(res), "segm")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    assert ours["ap_mask"] == pytest.approx(100 * ev.stats[0], abs=1e-12)
    assert ours["ap50_mask"] == pytest.approx(100 * ev.stats[1], abs=1e-12)
    assert 0 < ours["ap_mask"] < 100


def test_bad_and_empty_input() -> None:
    gt = square(4, 4, 12, 12)
    with pytest.raises(InputError, match="2 ground-truth samples but 1"):
        evaluate_detections([gt_sample([gt]), gt_sample([gt])], [dets([gt], [0.9])])
    with pytest.raises(InputError, match="empty annotations"):
        coco_ap(gt_to_coco([gt_sample([])]), [], "segm")
    none = evaluate_detections([gt_sample([gt])], [Instances.empty(H, W)])
    assert none["ap_mask"] == 0.0 and none["boundary_f"] == 0.0
    with pytest.raises(InputError, match="iou_type"):
        coco_ap(gt_to_coco([gt_sample([gt])]), [], "keypoints")


def _reference_band(mask: np.ndarray) -> np.ndarray:
    """Cheng et al.'s mask_to_boundary on the whole image: pad by one zero pixel, erode d times with OpenCV."""
    import cv2

    d = max(1, round(0.02 * np.hypot(*mask.shape)))
    padded = cv2.copyMakeBorder(mask.astype(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    eroded = cv2.erode(padded, np.ones((3, 3), np.uint8), iterations=d)[1:-1, 1:-1]
    return mask & ~eroded.astype(bool)


def _reference_f(pred: np.ndarray, gt: np.ndarray, bound_th: float) -> float:
    """DAVIS f_measure on the whole image (OpenCV dilation with a disk)."""
    import cv2

    r = int(np.ceil(bound_th * np.hypot(*pred.shape)))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    disk = ((x * x + y * y) <= r * r).astype(np.uint8)  # skimage's disk(r), as DAVIS uses
    fb, gb = seg2bmap(pred), seg2bmap(gt)
    fd = cv2.dilate(fb.astype(np.uint8), disk).astype(bool)
    gd = cv2.dilate(gb.astype(np.uint8), disk).astype(bool)
    if not fb.any() and not gb.any():
        return 1.0
    if not fb.any() or not gb.any():
        return 0.0
    p, rec = (fb & gd).sum() / fb.sum(), (gb & fd).sum() / gb.sum()
    return 0.0 if p + rec == 0 else 2 * p * rec / (p + rec)


def test_cropped_computation_equals_the_whole_image_reference() -> None:
    rng = np.random.default_rng(11)
    for k in range(60):
        h, w = (int(v) for v in rng.integers(10, 70, 2))
        masks = []
        for _ in range(2):
            m = np.zeros((h, w), bool)
            for _ in range(int(rng.integers(0, 3))):  # rectangles, some cut by the image border
                r0, c0 = int(rng.integers(-5, h)), int(rng.integers(-5, w))
                m[max(r0, 0) : r0 + int(rng.integers(1, 30)), max(c0, 0) : c0 + int(rng.integers(1, 30))] = True
            masks.append(m)
        np.testing.assert_array_equal(mask_to_boundary(masks[0]), _reference_band(masks[0]))
        th = (0.008, 0.05)[k % 2]
        assert boundary_f(masks[0], masks[1], th)[0] == pytest.approx(_reference_f(masks[0], masks[1], th), abs=1e-12)


def test_detections_at_another_resolution_are_rejected() -> None:
    gt = square(4, 4, 12, 12)
    small = Instances.empty(12, 16)
    with pytest.raises(InputError, match="paste masks"):
        evaluate_detections([gt_sample([gt])], [small])
