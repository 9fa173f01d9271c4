"""The consistency stage: the detector's masks checked, merged and repaired by their one-view object models.

In order, for the masks of one frame (all in the camera frame, the bench plane known):

1. **Pre-check on the mask alone** (:func:`transgrasp.shape.verify.precheck_mask`, a few ms): what never meets
   the bench, is larger than any lab vessel, or has no bench around its foot is dropped before any fit.
2. **Model** every other mask (the caller's ``fit``: standing or lying solid of revolution). What the pre-check
   dropped is no object and blocks no outline in these fits (nor in the merges' union fits).
3. **Merge**: two detections of one object become one. *Duplicates* (masks that mostly overlap and whose
   models coincide) keep the detection ranked higher by detector score x model IoU — no union, which would
   add the other's stray pixels; *fragments* (touching pieces, or pieces whose models coincide) are replaced by
   their union when one vessel explains the union at least as well as the better-explained piece (two
   neighbouring vessels rarely pass: one solid explains their union worse than either alone). At most ``4 x N``
   union fits per frame.
4. **Verify** each survivor (:func:`transgrasp.shape.verify.check_model`): dropped with its reason.
5. **Re-model** a kept outline that touched a detection step 4 dropped, without it as an occluder (it hides
   nothing).
6. **Recover** (``recover``): vessels the detector missed, proposed from the raw depth where something stands
   on the bench that no kept detection covers (:mod:`transgrasp.shape.recover`), modelled, merged (a glass
   wall's returns often come in pieces) and verified like detections, and kept only where the sensor saw the
   model's silhouette as glass.
7. **Repair** (``repair``, off by default): a kept mask its model explains well (IoU >= ``repair_min_iou``) is
   replaced by the model's silhouette, less the pixels a nearer kept object covers (the mask stays modal; the full
   silhouette is the amodal mask). The model's outline is the physical one: it drops the stray background a
   network mask bleeds into and fills the glass it misses — but where a network mask bites deep into one side the
   carved model is too thin there, which is why it is off (README, "The consistency stage").

Everything here is pure numpy/scipy on masks; the pipeline turns the result into its instances.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.shape.model import NoModel, ObjectModel, RevolutionModel
from transgrasp.shape.recover import glass_evidence, propose_from_depth
from transgrasp.shape.verify import VerifyConfig, check_model, precheck_mask, same_object

__all__ = ["Detection", "run_consistency"]

FitFn = Callable[[np.ndarray, np.ndarray], "ObjectModel | NoModel"]
"""``fit(mask, occupied)``: the model of ``mask``, the other objects being ``occupied & ~mask`` (its occluders)."""


@dataclass(eq=False)
class Detection:
    """One detection after the stage.

    Attributes:
        mask: (H, W) bool, modal (what is seen of it); the model's silhouette when ``repaired``.
        score: the detector's score (the best of its members).
        label: the detector's label (of its best-scored member).
        model: its object model.
        members: indices of the input detections it is made of (more than one when fragments were merged).
        amodal: (H, W) bool, the model's whole silhouette (seen or hidden behind a nearer object) when repaired.
        repaired: whether ``mask`` is the model's silhouette (else the detector's own mask).
        source: ``"detector"``, or ``"depth"`` for a vessel recovered from the raw depth (no members, score 0).
    """

    mask: np.ndarray
    score: float
    label: int
    model: ObjectModel | NoModel | None
    members: list[int] = field(default_factory=list)
    amodal: np.ndarray | None = None
    repaired: bool = False
    source: str = "detector"


def _rank(d: Detection) -> float:
    """Detector confidence x how well one vessel explains the mask: which of two duplicates to keep."""
    confidence = d.score if d.source == "detector" else 1.0  # proposals from the depth have no score
    return confidence * (d.model.iou if isinstance(d.model, ObjectModel) else 0.0)


def _box_list(mask: np.ndarray) -> list[float]:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))  # not every pixel's index
    return [float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)] if len(rows) else [0.0] * 4


def run_consistency(
    masks: np.ndarray,
    scores: np.ndarray,
    labels: np.ndarray,
    fit: FitFn,
    depth_m: np.ndarray | None,
    intrinsics: CameraIntrinsics,
    plane: tuple[np.ndarray, float],
    cfg: VerifyConfig,
    occupied: np.ndarray | None = None,
) -> tuple[list[Detection], list[dict[str, Any]], list[str]]:
    """The steps of the module docstring on one frame's detections.

    Args:
        masks: (N, H, W) bool, the detector's masks; ``scores``/``labels`` (N,).
        fit: ``(mask, occupied) -> model`` (the pipeline's fit, depth returns and shape settings bound in).
        plane: the bench ``(normal, offset_m)`` in the camera frame (``height = normal . p + offset``).
        occupied: (H, W) bool, the union of every detection (default: of ``masks``).

    Returns:
        ``(kept, rejected, notes)``: the detections that pass, in input order of their best member; one dict per
        dropped detection (``box``, ``score``, ``code``, ``reason``, ``n_mask_pixels``, ``stage``, ``detections``:
        the input indices it was made of); notes for the result.
    """
    masks = np.asarray(masks, dtype=bool)
    n = len(masks)
    occ: np.ndarray = np.asarray(masks.any(axis=0) if occupied is None else occupied, dtype=bool)
    notes: list[str] = []
    rejected: list[dict[str, Any]] = []

    def reject(mask: np.ndarray, score: float, why: tuple[str, str], stage: str, members: list[int]) -> None:
        rejected.append({"box": _box_list(mask), "score": float(score), "code": why[0], "reason": why[1],
                         "n_mask_pixels": int(mask.sum()), "stage": stage, "detections": members})

    passed = []
    for i in range(n):
        if cfg.precheck:
            why = precheck_mask(masks[i], depth_m, intrinsics, plane[0], plane[1], occ, cfg)
            if why is not None:
                reject(masks[i], scores[i], why, "precheck", [i])
                continue
        passed.append(i)
    if len(passed) < n:
        # what the pre-check dropped is no object: it hides nothing, so it blocks no outline in the fits (step 5's
        # reason, without a first fit against it and a second one without it)
        passed_at = np.zeros(n, dtype=bool)
        passed_at[passed] = True
        occ = occ & ~(masks[~passed_at].any(axis=0) & ~masks[passed_at].any(axis=0))
    dets = [Detection(masks[i].copy(), float(scores[i]), int(labels[i]), fit(masks[i], occ), [i]) for i in passed]

    merged = _merge(dets, fit, depth_m, intrinsics, plane, cfg, occ)
    if merged:
        notes.append(f"consistency: {merged} fragment(s) or duplicate(s) merged into the detection one vessel "
                     "explains")

    kept: list[Detection] = []
    for d in dets:
        why = check_model(d.model, d.mask, depth_m, intrinsics, cfg, plane, occ)
        if why is None:
            kept.append(d)
        else:
            reject(d.mask, d.score, why, "model", d.members)
    if rejected and kept:
        # what was dropped is not an object: it hides nothing, so a kept outline next to it carves again
        objects: np.ndarray = np.asarray(np.any([d.mask for d in kept], axis=0), dtype=bool)
        dropped = occ & ~objects
        for d in kept:
            if (_grow(d.mask, 4) & dropped).any():
                model = fit(d.mask, objects)
                if isinstance(model, ObjectModel) and check_model(
                        model, d.mask, depth_m, intrinsics, cfg, plane, objects) is None:
                    d.model = model
    if rejected:
        notes.append(f"consistency: {len(rejected)} detection(s) rejected ("
                     + ", ".join(sorted({r['code'] for r in rejected})) + ")")
    if cfg.recover and depth_m is not None:
        found, n_prop = _recover(kept, fit, depth_m, intrinsics, plane, cfg, n)
        if n_prop:
            notes.append(f"recovery: {n_prop} region(s) of the raw depth no detection covers were modelled, "
                         f"{len(found)} kept as vessels the detector missed")
        kept.extend(found)
    if cfg.repair:
        n_rep = _repair(kept, intrinsics, cfg)
        if n_rep:
            notes.append(f"consistency: {n_rep} mask(s) replaced by their model's silhouette")
    kept.sort(key=lambda d: min(d.members) if d.members else n)
    return kept, rejected, notes


def _recover(
    kept: list[Detection], fit: FitFn, depth_m: np.ndarray, intrinsics: CameraIntrinsics,
    plane: tuple[np.ndarray, float], cfg: VerifyConfig, n_inputs: int,
) -> tuple[list[Detection], int]:
    """Step 6: ``(recovered detections, number of proposals modelled)``."""
    covered = np.asarray(np.any([d.mask for d in kept], axis=0), dtype=bool) if kept else None
    props = propose_from_depth(depth_m, intrinsics, plane[0], plane[1], covered, cfg)
    if not props:
        return [], 0
    occ = np.zeros(depth_m.shape, bool) if covered is None else covered.copy()
    for p in props:
        occ |= p.mask
    dets: list[Detection] = []
    for p in props:
        if cfg.precheck and precheck_mask(p.mask, depth_m, intrinsics, plane[0], plane[1], occ, cfg) is not None:
            continue
        dets.append(Detection(p.mask, 0.0, 1, fit(p.mask, occ), [], source="depth"))
    _merge(dets, fit, depth_m, intrinsics, plane, cfg, occ)
    found = []
    for d in dets:
        if not isinstance(d.model, RevolutionModel):
            continue  # glass evidence is judged on solids of revolution only: recovered boxes are not kept
        if check_model(d.model, d.mask, depth_m, intrinsics, cfg, plane, occ) is not None:
            continue
        if glass_evidence(d.model, depth_m, intrinsics, cfg, mask=d.mask, occupied=occ, plane=plane,
                          noise_a=props[0].noise_a).is_glass(cfg):
            found.append(d)
    return found, len(props)


def _grow(mask: np.ndarray, px: int) -> np.ndarray:
    """``mask`` dilated by ``px`` pixels, computed on its bounding box (a full-frame dilation at 1280x720 costs
    ~3 ms a call, a tenth of the stage's budget per detection)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    out = np.zeros_like(mask, dtype=bool)
    if len(rows) == 0:
        return out
    v0, v1 = max(rows[0] - px, 0), min(rows[-1] + px + 1, mask.shape[0])
    u0, u1 = max(cols[0] - px, 0), min(cols[-1] + px + 1, mask.shape[1])
    out[v0:v1, u0:u1] = ndimage.binary_dilation(mask[v0:v1, u0:u1], iterations=px)
    return out


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Shared pixels over the smaller mask's."""
    small = min(int(a.sum()), int(b.sum()))
    return float((a & b).sum()) / small if small else 0.0


def _merge(
    dets: list[Detection], fit: FitFn, depth_m: np.ndarray | None, intrinsics: CameraIntrinsics,
    plane: tuple[np.ndarray, float], cfg: VerifyConfig, occ: np.ndarray,
) -> int:
    """Merge duplicates and fragments in place (see the module docstring); returns how many were merged away."""
    before = len(dets)
    grown = [_grow(d.mask, 3) for d in dets]
    budget = 4 * before  # union fits at most (a frame full of touching false detections stays cheap)
    changed = True
    while changed:
        changed = False
        for i in range(len(dets)):
            for j in range(i + 1, len(dets)):
                a, b = dets[i], dets[j]
                same = (isinstance(a.model, ObjectModel) and isinstance(b.model, ObjectModel)
                        and same_object(a.model, b.model, cfg))
                overlap = _overlap(a.mask, b.mask)
                if overlap > cfg.duplicate_overlap and (same or not isinstance(a.model, ObjectModel)
                                                         or not isinstance(b.model, ObjectModel)):
                    # one object detected twice: keep the better-explained, more confident one as it is
                    keep, drop = (a, b) if _rank(a) >= _rank(b) else (b, a)
                    keep.members += drop.members
                    keep.score = max(keep.score, drop.score)
                    k = j if drop is b else i
                    del dets[k], grown[k]
                    changed = True
                    break
                if budget <= 0 or not (same or (grown[i] & b.mask).any()):
                    continue
                budget -= 1
                union = a.mask | b.mask
                m_union = fit(union, occ)
                parts = [m.iou if isinstance(m, ObjectModel) else 0.0 for m in (a.model, b.model)]
                # one vessel must explain the union at least as well as it explains the better piece, also when
                # the pieces' models coincide: a union it explains worse holds something else (a neighbour's
                # piece; on held-out synthetic clutter such a merge cost a vessel its match)
                if not isinstance(m_union, ObjectModel) or m_union.iou < max(cfg.min_iou, max(parts)):
                    continue
                if check_model(m_union, union, depth_m, intrinsics, cfg, plane, occ) is not None:
                    continue
                lead = a if a.score >= b.score else b
                dets[i] = Detection(union, max(a.score, b.score), lead.label, m_union, a.members + b.members,
                                    source=lead.source)
                grown[i] = _grow(union, 3)
                del dets[j], grown[j]
                changed = True
                break
            if changed:
                break
    return before - len(dets)


def _repair(kept: list[Detection], intrinsics: CameraIntrinsics, cfg: VerifyConfig) -> int:
    """Replace well-explained masks by their models' silhouettes, modal (nearer kept objects cut them)."""
    depth: list[np.ndarray | None] = []
    for d in kept:
        if isinstance(d.model, ObjectModel) and d.model.iou >= cfg.repair_min_iou:
            z = d.model.render_depth(intrinsics)
            depth.append(z if (z > 0).any() else None)
        else:
            depth.append(None)
    for i, d in enumerate(kept):
        zi = depth[i]
        if zi is None:
            continue
        sil = zi > 0
        modal = sil.copy()
        for j, e in enumerate(kept):
            if j == i:
                continue
            zj = depth[j]
            if zj is None:
                modal &= ~e.mask  # a kept detector mask stays authoritative where it is
            else:
                modal &= ~((zj > 0) & (zj < zi))
        if modal.any():
            d.amodal, d.mask, d.repaired = sil, modal, True
    return sum(d.repaired for d in kept)
