"""Scores of one pipeline result on a real frame against its truth, and their totals.

Pure functions on arrays (and duck-typed truth / geometry objects), so they test without the pipeline.

Convention
----------
Camera frame ``"cam"`` (OpenCV), metres, degrees. Masks are (N, H, W) bool. Per frame:

* **masks** — predicted masks are matched one-to-one to the true ones by the Hungarian assignment that
  maximises the summed IoU (pairs with IoU 0 are not matches). Each true object reports the IoU of its
  match (0 = missed); it counts as *detected* at IoU >= ``detect_iou``. An unmatched prediction is a
  *fragment* when more than half of it lies inside the true object it overlaps most (that object has
  its own match), else a *false positive*.
* **depth** — over the union of the true masks where the true depth and the completed depth are both
  valid (> 0): RMSE and MAE (m), and the normal error (normals of both depths by
  :func:`transgrasp.geometry.normals_from_depth`); ``coverage`` = share of the true-mask pixels with a
  completed depth.
* **grasp** — for the chosen grasp (centre ``t``, closing direction = rotation column 1, width): the
  distance of ``t`` from the true axis line, the angle between the closing direction and the axis
  (0–90°, ideal 90; the totals use its tilt ``90 - angle``), and its width against the true diameter at
  the grasp's height. The grasp belongs to the true object its predicted mask is matched to (else the one
  that mask overlaps most, else the nearest axis).
* **fits** — for each matched object whose fitted geometry is known: the angle between the fitted and the
  true axis lines (0–90°), the fitted radius minus the true radius (m), and the distance of the fitted
  centroid from the true axis line (m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError

__all__ = [
    "MaskMatch",
    "angle_to_axis_deg",
    "axis_angle_error_deg",
    "depth_scores",
    "distance_to_line_m",
    "fit_scores",
    "grasp_scores",
    "iou_matrix",
    "match_masks",
    "score_frame",
    "score_result",
    "summarize",
]


class AxisTruth(Protocol):
    """What a true object offers (:class:`transgrasp.datasets.real_sample.ObjectTruth` has it); fields may be None."""

    axis_cam: np.ndarray | None
    centre_cam: np.ndarray | None
    radius_m: float | None

    def diameter_at(self, point_cam: np.ndarray) -> float | None: ...


def _unit(v: Any, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if not np.isfinite(n) or n < 1e-12:
        raise InputError(f"{name} must be a finite non-zero 3-vector, got {v.tolist()}")
    return v / n


def _masks(masks: np.ndarray | None, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    m = np.asarray(masks) if masks is not None else np.zeros((0, *(shape or (0, 0))), bool)
    if m.ndim == 2:
        m = m[None]
    if m.ndim != 3 or m.dtype != bool:
        raise InputError(f"{name} must be (N, H, W) bool, got {m.shape} {m.dtype}; threshold them (m > 0)")
    if shape is not None and m.shape[0] and m.shape[1:] != shape:
        raise InputError(f"{name} are {m.shape[1:]} but the image is {shape}")
    return m


# -------------------------------------------------------------------- masks
def iou_matrix(pred_masks: np.ndarray, true_masks: np.ndarray) -> np.ndarray:
    """(P, T) IoU of every predicted against every true mask (0 where both are empty)."""
    p = _masks(pred_masks, "pred_masks").reshape(len(pred_masks), -1).astype(np.float64)
    t = _masks(true_masks, "true_masks").reshape(len(true_masks), -1).astype(np.float64)
    if p.shape[0] and t.shape[0] and p.shape[1] != t.shape[1]:
        raise InputError(f"predicted masks have {p.shape[1]} pixels but true masks {t.shape[1]}; same size needed")
    inter = p @ t.T
    union = p.sum(axis=1)[:, None] + t.sum(axis=1)[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


@dataclass(frozen=True)
class MaskMatch:
    """One-to-one matching of predicted to true masks (see the module Convention).

    Attributes:
        iou: (T,) IoU of each true object's match (0 = no match).
        true_to_pred: (T,) index of the matched prediction, -1 = none.
        pred_to_true: (P,) index of the matched true object, -1 = none.
        pred_best_true: (P,) the true object each prediction overlaps most, -1 = none.
        fragments: indices of the unmatched predictions lying mostly inside an object.
        false_positives: indices of the other unmatched predictions.
        detect_iou: IoU at which a match counts as a detection.
    """

    iou: np.ndarray
    true_to_pred: np.ndarray
    pred_to_true: np.ndarray
    pred_best_true: np.ndarray
    fragments: list[int]
    false_positives: list[int]
    detect_iou: float = 0.5

    @property
    def n_detected(self) -> int:
        return int((self.iou >= self.detect_iou).sum())

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_true": len(self.iou),
            "n_pred": len(self.pred_to_true),
            "iou_per_true": [float(x) for x in self.iou],
            "matched_pred": [int(x) for x in self.true_to_pred],
            "n_detected": self.n_detected,
            "detect_iou": self.detect_iou,
            "n_false_positives": len(self.false_positives),
            "n_fragments": len(self.fragments),
            "false_positives": list(self.false_positives),
            "fragments": list(self.fragments),
        }


def match_masks(pred_masks: np.ndarray, true_masks: np.ndarray, detect_iou: float = 0.5) -> MaskMatch:
    """Hungarian matching of predicted to true masks by IoU, with fragments and false positives.

    >>> import numpy as np
    >>> t = np.zeros((1, 4, 4), bool); t[0, :, :2] = True
    >>> p = np.zeros((2, 4, 4), bool); p[0, :, :2] = True; p[1, :1, :1] = True
    >>> m = match_masks(p, t); m.iou.tolist(), m.fragments, m.false_positives
    ([1.0], [1], [])
    """
    from scipy.optimize import linear_sum_assignment

    pred = _masks(pred_masks, "pred_masks")
    true = _masks(true_masks, "true_masks")
    P, T = len(pred), len(true)
    iou = iou_matrix(pred, true) if P and T else np.zeros((P, T))
    true_to_pred = np.full(T, -1, np.int64)
    pred_to_true = np.full(P, -1, np.int64)
    if P and T:
        rows, cols = linear_sum_assignment(-iou)
        for r, c in zip(rows, cols):
            if iou[r, c] > 0:
                true_to_pred[c], pred_to_true[r] = r, c
    pred_best_true = np.full(P, -1, np.int64)
    fragments: list[int] = []
    false_pos: list[int] = []
    for p in range(P):
        if T:
            inter = (pred[p][None] & true).reshape(T, -1).sum(axis=1)
            if inter.max() > 0:
                pred_best_true[p] = int(np.argmax(iou[p]))
        if pred_to_true[p] >= 0:
            continue
        b = pred_best_true[p]
        inside = 0.0 if b < 0 else float((pred[p] & true[b]).sum()) / max(int(pred[p].sum()), 1)
        (fragments if b >= 0 and true_to_pred[b] >= 0 and inside > 0.5 else false_pos).append(p)
    best = np.array([iou[true_to_pred[t], t] if true_to_pred[t] >= 0 else 0.0 for t in range(T)], np.float64)
    return MaskMatch(best, true_to_pred, pred_to_true, pred_best_true, fragments, false_pos, float(detect_iou))


# -------------------------------------------------------------------- depth
def depth_scores(
    depth_pred_m: np.ndarray, depth_gt_m: np.ndarray, true_masks: np.ndarray, intrinsics: CameraIntrinsics
) -> dict[str, Any]:
    """Depth and normal errors inside the true masks where both depths are valid (module Convention).

    Returns:
        ``{rmse_m, mae_m, median_abs_m, normal_mean_deg, normal_median_deg, coverage, n_pixels}``; metrics
        are None without an evaluation pixel.
    """
    from transgrasp.evaluation.depth_metrics import normal_errors_from_depth

    pred = np.asarray(depth_pred_m, dtype=np.float32)
    gt = np.asarray(depth_gt_m, dtype=np.float32)
    if pred.shape != gt.shape or pred.ndim != 2:
        raise InputError(f"completed depth is {pred.shape} but true depth is {gt.shape}; both (H, W) metres")
    masks = _masks(true_masks, "true_masks", gt.shape)
    region = np.asarray(masks.any(axis=0)) if len(masks) else np.zeros(gt.shape, bool)
    out: dict[str, Any] = dict.fromkeys(
        ("rmse_m", "mae_m", "median_abs_m", "normal_mean_deg", "normal_median_deg", "coverage"))
    out["n_pixels"] = 0
    if not region.any():
        return out
    out["coverage"] = float((pred[region] > 0).mean())
    valid = region & (gt > 0) & (pred > 0) & np.isfinite(pred)
    if not valid.any():
        return out
    err = (pred[valid] - gt[valid]).astype(np.float64)
    out.update(rmse_m=float(np.sqrt(np.mean(err**2))), mae_m=float(np.mean(np.abs(err))),
               median_abs_m=float(np.median(np.abs(err))), n_pixels=int(valid.sum()))
    # normals on the masks' bounding box (plus a margin) with the intrinsics shifted to the crop
    rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
    y0, y1 = max(rows[0] - 2, 0), min(rows[-1] + 3, gt.shape[0])
    x0, x1 = max(cols[0] - 2, 0), min(cols[-1] + 3, gt.shape[1])
    K = intrinsics.cropped(x0, y0, x1 - x0, y1 - y0)
    crop = np.where(np.isfinite(pred), pred, 0)[y0:y1, x0:x1]
    ne = normal_errors_from_depth(crop, gt[y0:y1, x0:x1], K, valid[y0:y1, x0:x1])
    if ne["n_pixels"] > 0:
        out.update(normal_mean_deg=ne["normal_mean_deg"], normal_median_deg=ne["normal_median_deg"])
    return out


# ----------------------------------------------------------------- geometry
def distance_to_line_m(point: np.ndarray, line_point: np.ndarray, line_dir: np.ndarray) -> float:
    """Distance (m) of ``point`` from the line through ``line_point`` along ``line_dir``."""
    d = _unit(line_dir, "line direction")
    r = np.asarray(point, np.float64).reshape(3) - np.asarray(line_point, np.float64).reshape(3)
    return float(np.linalg.norm(r - (r @ d) * d))


def angle_to_axis_deg(direction: np.ndarray, axis: np.ndarray) -> float:
    """Angle (degrees, 0–90) between a direction and an axis line, sign-free: 0 = along it, 90 = across."""
    c = abs(float(_unit(direction, "direction") @ _unit(axis, "axis")))
    return float(np.degrees(np.arccos(np.clip(c, 0.0, 1.0))))


def axis_angle_error_deg(fitted_axis: np.ndarray, true_axis: np.ndarray) -> float:
    """Angle (degrees, 0–90) between two axis lines (their signs do not matter)."""
    return angle_to_axis_deg(fitted_axis, true_axis)


def grasp_scores(
    centre: np.ndarray,
    closing_axis: np.ndarray,
    width_m: float,
    axis_point: np.ndarray,
    axis_dir: np.ndarray,
    diameter_m: float | None,
) -> dict[str, Any]:
    """A grasp against a true axis: ``{centre_to_axis_m, closing_axis_angle_deg, closing_axis_tilt_deg,
    width_m, true_diameter_m, width_minus_diameter_m}`` (tilt = 90 - angle: 0 = closing across the axis)."""
    angle = angle_to_axis_deg(closing_axis, axis_dir)
    return {
        "centre_to_axis_m": distance_to_line_m(centre, axis_point, axis_dir),
        "closing_axis_angle_deg": angle,
        "closing_axis_tilt_deg": 90.0 - angle,
        "width_m": float(width_m),
        "true_diameter_m": None if diameter_m is None else float(diameter_m),
        "width_minus_diameter_m": None if diameter_m is None else float(width_m) - float(diameter_m),
    }


def fit_scores(
    fitted_axis: np.ndarray, fitted_centroid: np.ndarray, fitted_radius_m: float,
    true_axis: np.ndarray, true_point: np.ndarray, true_radius_m: float | None,
) -> dict[str, Any]:
    """A fitted object frame against the truth: ``{axis_angle_err_deg, radius_err_m (fitted - true),
    centroid_to_axis_m}``."""
    return {
        "axis_angle_err_deg": axis_angle_error_deg(fitted_axis, true_axis),
        "radius_err_m": None if true_radius_m is None else float(fitted_radius_m) - float(true_radius_m),
        "centroid_to_axis_m": distance_to_line_m(fitted_centroid, true_point, true_axis),
    }


def _has_axis(truth: Any) -> bool:
    return truth is not None and getattr(truth, "axis_cam", None) is not None and truth.centre_cam is not None


# -------------------------------------------------------------------- frame
def score_frame(
    *,
    true_masks: np.ndarray,
    pred_masks: np.ndarray,
    depth_pred_m: np.ndarray,
    depth_gt_m: np.ndarray | None,
    intrinsics: CameraIntrinsics,
    truths: Sequence[AxisTruth | None] = (),
    status: str = "refused",
    reasons: Sequence[str] = (),
    grasp: Any = None,
    grasp_pred_index: int | None = None,
    fitted: Sequence[Any] = (),
    detect_iou: float = 0.5,
) -> dict[str, Any]:
    """Every score of one frame (see the module Convention) as a JSON-ready dict.

    Args:
        true_masks, pred_masks: (T, H, W) and (P, H, W) bool.
        depth_pred_m: (H, W) the depth the pipeline used, metres, 0 = missing.
        depth_gt_m: (H, W) true depth, 0 = unknown; None = no depth truth (depth scores are None).
        intrinsics: of the images.
        truths: T objects with ``axis_cam``, ``centre_cam``, ``radius_m``, ``diameter_at(point)`` (or None).
        status, reasons: the pipeline's ``ok`` / ``refused`` (or ``error``: it failed on the frame) and why.
        grasp: the chosen grasp (``translation``, ``closing_axis``, ``width``) or None.
        grasp_pred_index: index of the predicted mask the grasp belongs to.
        fitted: P fitted geometries (``axis``, ``centroid``, ``radius``) or None each.
    """
    H, W = intrinsics.height, intrinsics.width
    true = _masks(true_masks, "true_masks", (H, W))
    pred = _masks(pred_masks, "pred_masks", (H, W))
    if truths and len(truths) != len(true):
        raise InputError(f"{len(truths)} truths for {len(true)} true masks; give one per mask (None = unknown)")
    match = match_masks(pred, true, detect_iou)
    out: dict[str, Any] = {"status": status, "reasons": list(reasons), "masks": match.to_dict()}
    out["depth"] = None if depth_gt_m is None else depth_scores(depth_pred_m, depth_gt_m, true, intrinsics)
    out["grasp"] = None
    if grasp is not None and truths:
        centre = np.asarray(grasp.translation, np.float64)
        t_idx, how = -1, ""
        if grasp_pred_index is not None and 0 <= grasp_pred_index < len(pred):
            t_idx = int(match.pred_to_true[grasp_pred_index])
            how = "matched mask"
            if t_idx < 0:
                t_idx, how = int(match.pred_best_true[grasp_pred_index]), "most-overlapped object"
        if t_idx < 0 or not _has_axis(truths[t_idx]):
            with_axis = [i for i, tr in enumerate(truths) if _has_axis(tr)]
            if with_axis:
                t_idx = min(with_axis, key=lambda i: distance_to_line_m(
                    centre, truths[i].centre_cam, truths[i].axis_cam))  # type: ignore[arg-type, union-attr]
                how = "nearest axis"
        tr = truths[t_idx] if t_idx >= 0 else None
        if tr is not None and _has_axis(tr):
            g = grasp_scores(centre, grasp.closing_axis, grasp.width, tr.centre_cam,  # type: ignore[arg-type]
                             tr.axis_cam, tr.diameter_at(centre))  # type: ignore[arg-type]
            out["grasp"] = {"true_object": t_idx, "associated_by": how, **g}
    fits = []
    for p, geom in enumerate(fitted):
        t = int(match.pred_to_true[p]) if p < len(match.pred_to_true) else -1
        if geom is None or t < 0 or not truths or not _has_axis(truths[t]):
            continue
        tr = truths[t]
        fits.append({"pred": p, "true_object": t, **fit_scores(
            geom.axis, geom.centroid, geom.radius, tr.axis_cam, tr.centre_cam, tr.radius_m)})  # type: ignore
    out["fits"] = fits
    return out


def score_result(sample: Any, result: Any, detect_iou: float = 0.5) -> dict[str, Any]:
    """:func:`score_frame` of a :class:`~transgrasp.pipeline.PipelineResult` on a
    :class:`~transgrasp.datasets.real_sample.RealSample` (duck-typed: evaluation does not import either room)."""
    refusal = getattr(result, "refusal", None)
    scores = score_frame(
        true_masks=sample.masks,
        pred_masks=result.instances.masks,
        depth_pred_m=result.depth_completed_m,
        depth_gt_m=sample.depth_gt_m,
        intrinsics=sample.frame.intrinsics,
        truths=sample.truths,
        status=result.status,
        reasons=result.reasons,
        grasp=result.chosen,
        grasp_pred_index=result.chosen_object,
        fitted=[o.geometry for o in result.objects],
        detect_iou=detect_iou,
    )
    scores["refusal_gates"] = dict(refusal.reasons) if refusal is not None else {}
    scores["objects_skipped"] = [o.skipped for o in result.objects if o.skipped]
    return scores


# ------------------------------------------------------------------- totals
def _stats(values: Sequence[float]) -> dict[str, Any]:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], np.float64)
    if not v.size:
        return {"n": 0, "median": None, "p90": None, "max": None, "min": None, "mean": None}
    return {"n": int(v.size), "median": float(np.median(v)), "p90": float(np.percentile(v, 90)),
            "max": float(v.max()), "min": float(v.min()), "mean": float(v.mean())}


def summarize(frames: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Totals over frames scored by :func:`score_frame`: median / p90 / max / min / mean and counts."""
    masks = [f["masks"] for f in frames]
    depth = [f["depth"] for f in frames if f.get("depth")]
    grasps = [f["grasp"] for f in frames if f.get("grasp")]
    fits = [x for f in frames for x in f.get("fits", [])]
    n_ok = sum(f["status"] == "ok" for f in frames)
    gates: dict[str, int] = {}
    gate_frames: dict[str, int] = {}
    for f in frames:
        for k, v in (f.get("refusal_gates") or {}).items():
            gates[k] = gates.get(k, 0) + int(v)
            gate_frames[k] = gate_frames.get(k, 0) + 1
    return {
        "n_frames": len(frames),
        "grasps_chosen": f"{n_ok}/{len(frames)}",
        "n_ok": n_ok,
        "n_refused": sum(f["status"] == "refused" for f in frames),
        "n_error": sum(f["status"] == "error" for f in frames),
        "refusal_gate_candidates": dict(sorted(gates.items(), key=lambda kv: -kv[1])),
        "refusal_gate_frames": dict(sorted(gate_frames.items(), key=lambda kv: -kv[1])),
        "grasps_off_true_objects": sum(g["associated_by"] == "nearest axis" for g in grasps),
        "masks": {
            "n_true": sum(m["n_true"] for m in masks),
            "n_pred": sum(m["n_pred"] for m in masks),
            "n_detected": sum(m["n_detected"] for m in masks),
            "n_false_positives": sum(m["n_false_positives"] for m in masks),
            "n_fragments": sum(m["n_fragments"] for m in masks),
            "iou": _stats([x for m in masks for x in m["iou_per_true"]]),
        },
        "depth": {k: _stats([d[k] for d in depth]) for k in
                  ("rmse_m", "mae_m", "median_abs_m", "normal_mean_deg", "normal_median_deg", "coverage")},
        "grasp": {k: _stats([g[k] for g in grasps]) for k in
                  ("centre_to_axis_m", "closing_axis_tilt_deg", "width_m", "width_minus_diameter_m")},
        "fits": {k: _stats([x[k] for x in fits]) for k in ("axis_angle_err_deg", "radius_err_m", "centroid_to_axis_m")},
    }
