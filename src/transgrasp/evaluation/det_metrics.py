"""Instance-segmentation metrics: AP_box / AP_mask (pycocotools), Boundary IoU AP, Boundary F.

- **AP_box, AP_mask** are pycocotools' ``COCOeval`` (``iouType`` ``"bbox"`` / ``"segm"``), unchanged:
  AP averaged over IoU 0.50:0.05:0.95, all areas, 100 detections per image, in percent.
- **Boundary IoU AP** follows Cheng et al. 2021 ("Boundary IoU: Improving Object-Centric Image
  Segmentation Evaluation", and their ``boundary-iou-api``): each mask's boundary band is
  ``mask - erode(mask)`` with ``d = max(1, round(0.02 x image diagonal))`` 3x3 erosions, the image
  border counting as outside; the IoU of a (detection, GT) pair is ``min(mask IoU, boundary IoU)``.
  We plug that IoU into COCO matching by subclassing ``COCOeval`` and overriding ``computeIoU``
  (the rest of ``evaluate``/``accumulate``/``summarize`` is pycocotools' own): detections are sorted
  and truncated exactly as the parent does, mask IoU comes from ``maskUtils.iou`` on the
  segmentation RLEs and boundary IoU from ``maskUtils.iou`` on boundary-band RLEs precomputed per
  annotation. Crowd GT uses pycocotools' crowd IoU for both terms.
- **Boundary F** follows DAVIS (Perazzi et al. 2016, ``davis2017-evaluation``): one-pixel boundary
  maps (``seg2bmap``), matched within a disk of radius ``ceil(0.008 x diagonal)``; precision,
  recall and F per pair. Detections are matched one-to-one to GT of the same class (Hungarian on
  mask IoU, IoU >= 0.5, score >= 0.5); ``boundary_f`` averages F over the matched pairs and
  ``boundary_f_all_gt`` over all GT instances with unmatched ones counting 0.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.instances import Instances

__all__ = [
    "boundary_f",
    "boundary_iou",
    "coco_ap",
    "detections_to_coco",
    "evaluate_detections",
    "gt_to_coco",
    "mask_to_boundary",
    "match_instances",
    "seg2bmap",
]

_STAT_NAMES = ("ap", "ap50", "ap75", "ap_small", "ap_medium", "ap_large",
               "ar1", "ar10", "ar100", "ar_small", "ar_medium", "ar_large")


# ------------------------------------------------------------ boundary IoU
def mask_to_boundary(mask: np.ndarray, dilation_ratio: float = 0.02) -> np.ndarray:
    """Boundary band of a binary mask (Cheng et al. 2021): ``mask - erode(mask, 3x3, d times)``.

    Args:
        mask: (H, W) bool.
        dilation_ratio: band width as a fraction of the image diagonal; ``d = max(1, round(ratio * diag))``.

    Returns:
        (H, W) bool band (pixels of the mask within ``d`` pixels of its outside; the image border is outside).
    """
    from scipy.ndimage import binary_erosion

    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise InputError(f"mask must be (H, W), got shape {mask.shape}")
    H, W = mask.shape
    d = max(1, round(float(dilation_ratio * np.hypot(H, W))))  # Python round, as the reference code
    out = np.zeros_like(mask)
    crop = _crop(mask, margin=1)
    if crop is None:
        return out
    # Erosion only acts near the mask, so work in its box grown by one empty pixel: outside it is all 0,
    # which is exactly what border_value=0 assumes (and the image border counts as outside, as in the reference).
    m = mask[crop]
    out[crop] = m & ~binary_erosion(m, structure=np.ones((3, 3), bool), iterations=d, border_value=0)
    return out


def _crop(*masks: np.ndarray, margin: int) -> tuple[slice, slice] | None:
    """The bounding box of the union of ``masks`` grown by ``margin`` (clipped to the image); None if all empty."""
    union = np.logical_or.reduce([np.asarray(m, bool) for m in masks])
    rows = np.flatnonzero(union.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(union.any(axis=0))
    H, W = union.shape
    return (slice(max(rows[0] - margin, 0), min(rows[-1] + margin + 1, H)),
            slice(max(cols[0] - margin, 0), min(cols[-1] + margin + 1, W)))


def boundary_iou(gt: np.ndarray, dt: np.ndarray, dilation_ratio: float = 0.02) -> float:
    """Boundary IoU of two (H, W) masks: IoU of their boundary bands (1.0 when both are empty)."""
    gb = mask_to_boundary(gt, dilation_ratio)
    db = mask_to_boundary(dt, dilation_ratio)
    union = np.logical_or(gb, db).sum()
    return 1.0 if union == 0 else float(np.logical_and(gb, db).sum() / union)


# ------------------------------------------------------------- boundary F
def seg2bmap(mask: np.ndarray) -> np.ndarray:
    """DAVIS one-pixel boundary map of a binary mask (a pixel differs from its E, S or SE neighbour)."""
    seg = np.asarray(mask, dtype=bool)
    e = np.zeros_like(seg)
    s = np.zeros_like(seg)
    se = np.zeros_like(seg)
    e[:, :-1] = seg[:, 1:]
    s[:-1, :] = seg[1:, :]
    se[:-1, :-1] = seg[1:, 1:]
    b = (seg ^ e) | (seg ^ s) | (seg ^ se)
    b[-1, :] = seg[-1, :] ^ e[-1, :]
    b[:, -1] = seg[:, -1] ^ s[:, -1]
    b[-1, -1] = False
    return b


def _disk(radius: int) -> np.ndarray:
    r = int(radius)
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    return (x * x + y * y) <= r * r


def boundary_f(pred: np.ndarray, gt: np.ndarray, bound_th: float = 0.008) -> tuple[float, float, float]:
    """DAVIS boundary measure of one (H, W) prediction against its GT: ``(F, precision, recall)`` in [0, 1].

    ``bound_th`` < 1 is a fraction of the image diagonal (radius ``ceil(bound_th * diag)`` pixels),
    >= 1 a radius in pixels. Both empty: (1, 1, 1); one empty: F = 0.
    """
    from scipy.ndimage import binary_dilation

    pred = np.asarray(pred, dtype=bool)
    gt = np.asarray(gt, dtype=bool)
    if pred.shape != gt.shape or pred.ndim != 2:
        raise InputError(f"boundary_f needs two (H, W) masks of one size, got {pred.shape} and {gt.shape}")
    radius = bound_th if bound_th >= 1 else int(np.ceil(bound_th * np.hypot(*pred.shape)))
    crop = _crop(pred, gt, margin=int(radius) + 1)
    if crop is None:
        return 1.0, 1.0, 1.0
    # Boundaries and their dilations stay within the masks' box grown by the radius (+1 for seg2bmap's
    # outer pixels); inside an image the grown box ends in empty rows/columns, so the result is unchanged.
    fg_b = seg2bmap(pred[crop])
    gt_b = seg2bmap(gt[crop])
    disk = _disk(int(radius))
    fg_dil = binary_dilation(fg_b, structure=disk)
    gt_dil = binary_dilation(gt_b, structure=disk)
    n_fg, n_gt = int(fg_b.sum()), int(gt_b.sum())
    if n_fg == 0 and n_gt == 0:
        return 1.0, 1.0, 1.0
    if n_fg == 0:
        return 0.0, 1.0, 0.0
    if n_gt == 0:
        return 0.0, 0.0, 1.0
    precision = float((fg_b & gt_dil).sum() / n_fg)
    recall = float((gt_b & fg_dil).sum() / n_gt)
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return f, precision, recall


def match_instances(
    gt_masks: np.ndarray, gt_labels: np.ndarray, dt_masks: np.ndarray, dt_labels: np.ndarray,
    min_iou: float = 0.5,
) -> list[tuple[int, int, float]]:
    """One-to-one (gt index, dt index, mask IoU) pairs of equal label with IoU >= ``min_iou`` (Hungarian)."""
    from scipy.optimize import linear_sum_assignment

    if len(gt_masks) == 0 or len(dt_masks) == 0:
        return []
    g = np.asarray(gt_masks, bool).reshape(len(gt_masks), -1).astype(np.float64)
    d = np.asarray(dt_masks, bool).reshape(len(dt_masks), -1).astype(np.float64)
    inter = g @ d.T
    union = g.sum(1)[:, None] + d.sum(1)[None, :] - inter
    iou = np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)
    iou = np.where(np.asarray(gt_labels)[:, None] == np.asarray(dt_labels)[None, :], iou, 0.0)
    rows, cols = linear_sum_assignment(-iou)
    return [(int(r), int(c), float(iou[r, c])) for r, c in zip(rows, cols) if iou[r, c] >= min_iou]


# ------------------------------------------------------------- COCO glue
def gt_to_coco(samples: Sequence[Any], categories: Mapping[int, str] | None = None) -> dict[str, Any]:
    """COCO ground-truth dict from :class:`~transgrasp.datasets.Sample` objects (image ids 1..n in order).

    Each annotation carries the segmentation RLE, its bbox/area from pycocotools and ``iscrowd``.
    """
    from pycocotools import mask as mask_utils

    from transgrasp.datasets.coco import mask_to_rle

    images: list[dict[str, Any]] = []
    anns: list[dict[str, Any]] = []
    cats: dict[int, str] = dict(categories) if categories is not None else {}
    for image_id, s in enumerate(samples, start=1):
        H, W = s.image_size
        images.append({"id": image_id, "width": W, "height": H, "file_name": str(s.sample_id)})
        for k in range(len(s)):
            rle = mask_to_rle(s.masks[k])
            label = int(s.labels[k])
            if categories is None:
                cats.setdefault(label, s.label_names[k])
            anns.append({
                "id": len(anns) + 1, "image_id": image_id, "category_id": label, "segmentation": rle,
                "area": float(mask_utils.area(rle)), "bbox": [float(v) for v in mask_utils.toBbox(rle)],
                "iscrowd": int(bool(s.iscrowd[k])),
            })
    return {"images": images, "annotations": anns,
            "categories": [{"id": int(c), "name": n} for c, n in sorted(cats.items())]}


def detections_to_coco(detections: Sequence[Instances], image_ids: Sequence[int] | None = None) -> list[dict]:
    """COCO result list (``image_id, category_id, score, segmentation, bbox``) from per-image :class:`Instances`.

    Boxes are converted from ``[x1, y1, x2, y2]`` to COCO ``[x, y, w, h]``.
    """
    from transgrasp.datasets.coco import mask_to_rle

    ids = list(image_ids) if image_ids is not None else list(range(1, len(detections) + 1))
    if len(ids) != len(detections):
        raise InputError(f"{len(detections)} detection sets but {len(ids)} image ids")
    out: list[dict] = []
    for image_id, det in zip(ids, detections):
        if not isinstance(det, Instances):
            raise InputError(f"detections must be transgrasp.core.Instances, got {type(det).__name__}")
        for k in range(len(det)):
            x1, y1, x2, y2 = (float(v) for v in det.boxes[k])
            out.append({"image_id": int(image_id), "category_id": int(det.labels[k]), "score": float(det.scores[k]),
                        "segmentation": mask_to_rle(det.masks[k]), "bbox": [x1, y1, x2 - x1, y2 - y1]})
    return out


def _quiet(fn: Any, *args: Any) -> Any:
    """pycocotools prints progress to stdout; keep it out of the user's terminal and JSON pipes."""
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*args)


def _boundary_cocoeval() -> type:
    from pycocotools import mask as mask_utils
    from pycocotools.cocoeval import COCOeval

    class BoundaryCOCOeval(COCOeval):  # type: ignore[misc]
        """COCOeval whose IoU is ``min(mask IoU, boundary IoU)`` (Cheng et al. 2021)."""

        def computeIoU(self, imgId: int, catId: int) -> Any:
            p = self.params
            if p.useCats:
                gt = self._gts[imgId, catId]
                dt = self._dts[imgId, catId]
            else:
                gt = [_ for cId in p.catIds for _ in self._gts[imgId, cId]]
                dt = [_ for cId in p.catIds for _ in self._dts[imgId, cId]]
            if len(gt) == 0 and len(dt) == 0:
                return []
            inds = np.argsort([-d["score"] for d in dt], kind="mergesort")
            dt = [dt[i] for i in inds]
            if len(dt) > p.maxDets[-1]:
                dt = dt[0 : p.maxDets[-1]]
            iscrowd = [int(o["iscrowd"]) for o in gt]
            mask_iou = mask_utils.iou([d["segmentation"] for d in dt], [g["segmentation"] for g in gt], iscrowd)
            bnd_iou = mask_utils.iou([d["boundary"] for d in dt], [g["boundary"] for g in gt], iscrowd)
            if len(dt) == 0 or len(gt) == 0:
                return mask_iou
            return np.minimum(mask_iou, bnd_iou)

    return BoundaryCOCOeval


def _add_boundary(coco: Any, dilation_ratio: float) -> None:
    from transgrasp.datasets.coco import mask_to_rle, rle_to_mask

    for ann in coco.dataset["annotations"]:
        mask = rle_to_mask(coco.annToRLE(ann))
        ann["boundary"] = mask_to_rle(mask_to_boundary(mask, dilation_ratio))


def coco_ap(
    gt: Mapping[str, Any], detections: Sequence[Mapping[str, Any]], iou_type: str = "segm",
    dilation_ratio: float = 0.02,
) -> dict[str, float]:
    """Run COCOeval; returns its 12 summary statistics in percent (``"ap"``, ``"ap50"``, ..., ``"ar100"``, ...).

    Args:
        gt: COCO ground-truth dict (``images``, ``annotations``, ``categories``).
        detections: COCO result list (``image_id``, ``category_id``, ``score`` and ``bbox`` or ``segmentation``).
        iou_type: ``"bbox"``, ``"segm"`` or ``"boundary"`` (Boundary IoU AP, see module docstring).
        dilation_ratio: boundary band width for ``"boundary"``.

    With no detections at all every AP is 0 (pycocotools cannot load an empty result list).
    """
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    if iou_type not in ("bbox", "segm", "boundary"):
        raise InputError(f"iou_type must be 'bbox', 'segm' or 'boundary', got {iou_type!r}")
    if not gt.get("images"):
        raise InputError("ground truth has no images; nothing to evaluate")
    if not gt.get("annotations"):
        raise InputError("ground truth has no annotations (empty annotations); AP is undefined")
    if not detections:
        return dict.fromkeys(_STAT_NAMES, 0.0)
    coco_gt = COCO()
    coco_gt.dataset = {k: (list(v) if isinstance(v, list) else v) for k, v in gt.items()}
    coco_gt.dataset["annotations"] = [dict(a) for a in gt["annotations"]]
    _quiet(coco_gt.createIndex)
    coco_dt = _quiet(coco_gt.loadRes, [dict(d) for d in detections])
    if iou_type == "boundary":
        _add_boundary(coco_gt, dilation_ratio)
        _add_boundary(coco_dt, dilation_ratio)
        evaluator = _boundary_cocoeval()(coco_gt, coco_dt, "segm")
    else:
        evaluator = COCOeval(coco_gt, coco_dt, iou_type)
    _quiet(evaluator.evaluate)
    _quiet(evaluator.accumulate)
    _quiet(evaluator.summarize)
    # pycocotools reports -1 where a statistic is undefined (e.g. no GT of that area); keep it as -1.
    return {name: (float(v) * 100.0 if v >= 0 else -1.0) for name, v in zip(_STAT_NAMES, evaluator.stats)}


def evaluate_detections(
    samples: Sequence[Any],
    detections: Sequence[Instances],
    *,
    categories: Mapping[int, str] | None = None,
    dilation_ratio: float = 0.02,
    bound_th: float = 0.008,
    match_iou: float = 0.5,
    score_threshold: float = 0.5,
) -> dict[str, float]:
    """All detection metrics of issue 6 over a set of images, in percent.

    Args:
        samples: ground truth, one :class:`~transgrasp.datasets.Sample` per image.
        detections: one :class:`Instances` per image, same order and image size.
        categories: id -> name (default: the labels and names found in ``samples``).
        dilation_ratio: Boundary IoU band width (fraction of the diagonal).
        bound_th: Boundary F matching radius (fraction of the diagonal).
        match_iou, score_threshold: pairing rule for Boundary F (see module docstring).

    Returns:
        ``{"ap_box", "ap_mask", "boundary_iou_ap", "boundary_f", "boundary_f_all_gt", "ap50_box", "ap75_box",
        "ap50_mask", "ap75_mask", "n_images", "n_gt", "n_matched"}``.
    """
    if len(samples) != len(detections):
        raise InputError(f"{len(samples)} ground-truth samples but {len(detections)} detection sets")
    for s, d in zip(samples, detections):
        if tuple(d.image_size) != tuple(s.image_size):
            raise InputError(f"sample {s.sample_id}: detections are for {d.image_size} but the image is "
                             f"{s.image_size}; paste masks at the image's resolution")
    gt = gt_to_coco(samples, categories)
    dts = detections_to_coco(detections)
    box = coco_ap(gt, dts, "bbox")
    segm = coco_ap(gt, dts, "segm")
    bnd = coco_ap(gt, dts, "boundary", dilation_ratio)
    f_scores: list[float] = []
    n_gt = 0
    for s, d in zip(samples, detections):
        keep = ~s.iscrowd
        n_gt += int(keep.sum())
        confident = d.scores >= score_threshold
        pairs = match_instances(s.masks[keep], s.labels[keep], d.masks[confident], d.labels[confident], match_iou)
        gt_masks, dt_masks = s.masks[keep], d.masks[confident]
        f_scores += [boundary_f(dt_masks[j], gt_masks[i], bound_th)[0] for i, j, _ in pairs]
    n_matched = len(f_scores)
    return {
        "ap_box": box["ap"],
        "ap_mask": segm["ap"],
        "boundary_iou_ap": bnd["ap"],
        "boundary_f": 100.0 * float(np.mean(f_scores)) if f_scores else 0.0,
        "boundary_f_all_gt": 100.0 * float(np.sum(f_scores)) / n_gt if n_gt else 0.0,
        "ap50_box": box["ap50"],
        "ap75_box": box["ap75"],
        "ap50_mask": segm["ap50"],
        "ap75_mask": segm["ap75"],
        "ap50_boundary": bnd["ap50"],
        "n_images": float(len(samples)),
        "n_gt": float(n_gt),
        "n_matched": float(n_matched),
    }
