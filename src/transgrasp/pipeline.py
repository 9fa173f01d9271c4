"""The end-to-end pipeline: one RGB-D frame in, a safe grasp (or a reasoned refusal) and a plan out.

Stages (each timed, each swappable through :class:`PipelineConfig`):

1. **segmentation** — TransGraspNet-Det (``"network"``) or instances the caller gives
   (``"given"``, e.g. ground truth) → :class:`~transgrasp.core.instances.Instances`.
2. **depth** — TransGraspNet-Depth (``"network"``), the classical fill of holes inside the
   masks (``"classical"``), the raw sensor depth (``"raw"``) or a depth the caller gives
   (``"given"``, e.g. ground truth) → completed depth (H, W) metres.
3. **geometry** — per instance: back-projection inside the (eroded) mask, normals, the
   object frame (:func:`~transgrasp.geometry.fit_object_frame`) and the table plane.
4. **candidates** — the antipodal sampler (``"sampler"``) or grasps the caller gives
   (``"given"``: graspnetAPI / Contact-GraspNet output converted by the adapters).
5. **refine** — S_raw … S_Q, S_final and the safety gates → the chosen grasp or a Refusal.
6. **plan** — with ``frame.T_base_cam``: the pick-transport-place plan (ruckig) with its
   slosh check; without it the plan is skipped and the result says so.

Frames of any resolution go in; the networks run at their own input size and every
image output comes back at the input resolution.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy import ndimage

from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame, validate_depth_m
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.core.instances import Instances
from transgrasp.execution.config import ExecutionConfig
from transgrasp.geometry import (
    ObjectGeometry,
    PointCloud,
    TablePlane,
    backproject,
    fit_object_frame,
    fit_plane_ransac,
    normals_from_depth,
)
from transgrasp.grasp import (
    RefineConfig,
    Refusal,
    SamplerConfig,
    ScoredGrasps,
    sample_antipodal_grasps,
    score_grasps,
    vessel_com,
)
from transgrasp.shape import NoModel, ObjectModel, ShapeConfig, fit_object_model
from transgrasp.shape.consistency import run_consistency
from transgrasp.shape.model import pixel_rays
from transgrasp.shape.verify import VerifyConfig

__all__ = [
    "DEPTH_SOURCES",
    "ModelCompleter",
    "ObjectResult",
    "Pipeline",
    "PipelineConfig",
    "PipelineResult",
    "largest_depth_group",
]

DEPTH_SOURCES = {0: "missing", 1: "measured", 2: "model", 3: "completed"}
"""Codes of ``PipelineResult.depth_source_map``: 'completed' = the network, classical fill or a given depth."""


@dataclass
class PipelineConfig:
    """Which implementation runs each stage, and their settings."""

    segmentation: Literal["network", "given"] = "network"
    """'network': TransGraspNet-Det; 'given': Instances passed to the call (e.g. ground truth)."""
    depth: Literal["model", "network", "classical", "raw", "given"] = "model"
    """'model': each object's one-view model (:mod:`transgrasp.shape`) rendered where it explains the mask, and
    ``depth_fallback`` for the pixels no model explains; 'network': TransGraspNet-Depth; 'classical': IP-Basic-style
    fill inside the masks; 'raw': sensor depth as is; 'given': a depth passed to the call."""
    depth_fallback: Literal["network", "classical", "raw"] = "classical"
    """With depth='model': how the pixels no model explains are completed."""
    object_model: Literal["revolution", "off"] = "revolution"
    """'revolution': fit a solid of revolution (standing, or lying) to every mask from the silhouette, the bench
    plane and the depth returns that agree with it — or, where none explains the mask, an upright box
    (``shape.fallback``); where it fits, its completed surface (front and back) and
    frame are what the grasp is planned on, whatever the depth source. 'off': plan on the back-projected
    (completed) depth only."""
    shape: ShapeConfig = field(default_factory=ShapeConfig)
    """Object-model fitting settings."""
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    """The consistency stage: detections checked against their object models (fragments merged, impossible
    ones dropped with the reason); by default on the detector's masks only."""
    candidates: Literal["sampler", "given"] = "sampler"
    """'sampler': our antipodal sampler; 'given': a GraspGroup passed to the call (graspnetAPI/Contact-GraspNet)."""
    transparent_labels_only: bool = False
    """Skip instances whose label is 'distractor' (only when the segmenter knows label names)."""
    mask_erosion_px: int = 2
    """Erode each mask by this many pixels before back-projection so edge pixels of the background stay out."""
    min_object_points: int = 60
    """Objects with fewer valid 3-D points are reported as too small to grasp safely."""
    below_table_m: float = 0.005
    """Mask pixels whose point lies more than this below the table plane are background seen through or past
    the glass (nothing of an object standing on the table is below it) and are dropped (0 = keep them)."""
    depth_gap_m: float = 0.03
    """A mask whose depths split into groups separated by more than this gap holds more than the object (the
    wall or another vessel behind it); only the largest group is kept (0 = keep every depth)."""
    model_surface_step_m: float = 0.003
    """Spacing of the points sampled on an object model's surface (the grasp stage's object cloud)."""
    refuse_unplaced: bool = True
    """No grasp on an object whose model nothing places (``ObjectModel.placed`` false: its foot hidden and too few
    returns on it): along the line of sight it may stand decimetres from where the model is, so a grasp on it is a
    guess. The object is still located and reported (skipped, with the reason)."""
    max_scene_points: int = 20000
    """Scene points used for collision checks (randomly subsampled, seeded)."""
    normals: Literal["image", "knn"] = "image"
    """Normals from depth-image differences ('image') or k-NN PCA on the object cloud ('knn')."""
    sampler: SamplerConfig = field(default_factory=lambda: SamplerConfig(n_seeds=96, max_candidates=300))
    """Antipodal sampler settings (fewer seeds than the sampler's default: the refiner needs a good top-10,
    not 1,000 candidates, and this stage dominates the frame's latency)."""
    refine: RefineConfig = field(default_factory=RefineConfig)
    """Score weights, sigmas and safety gates."""
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    """Motion limits, plan geometry and slosh settings."""
    plan: bool = True
    """Make the execution plan when the frame has T_base_cam."""
    seed: int = 0
    """Seed of every random choice in the pipeline."""

    def depth_stage(self) -> str:
        """The per-pixel completion that runs: ``depth``, or ``depth_fallback`` under depth='model'."""
        return self.depth_fallback if self.depth == "model" else self.depth


@dataclass
class ObjectResult:
    """One detected object: its cloud, geometry, scored candidates and choice."""

    index: int
    """0-based instance index; its id in instances.png is index + 1."""
    label: int
    score: float
    n_mask_pixels: int
    cloud: PointCloud | None = None
    geometry: ObjectGeometry | None = None
    scored: ScoredGrasps | None = None
    choice: Grasp | Refusal | None = None
    model: ObjectModel | NoModel | None = None
    """The one-view object model, or why there is none (None: not attempted)."""
    members: list[int] = field(default_factory=list)
    """The detector's instances this object was made of (more than one: fragments or duplicates merged); empty
    when the consistency stage did not run."""
    amodal_mask: np.ndarray | None = None
    """(H, W) bool, the model's whole silhouette (also where a nearer object hides it) when the consistency stage
    replaced the detector's mask by the model's outline (the instance mask is then the modal part); else None."""
    source: str = "detector"
    """Where the object's mask came from: ``"detector"`` (or the caller's instances), or ``"depth"`` when the
    consistency stage recovered a vessel the detector missed from the raw depth (``members`` is then empty)."""
    skipped: str | None = None
    """Why the object got no grasp analysis (too few points, ...), else None."""

    @property
    def chosen(self) -> Grasp | None:
        return self.choice if isinstance(self.choice, Grasp) else None

    def best_final_score(self) -> float:
        if self.scored is None or self.chosen is None:
            return -np.inf
        return float(self.scored.components["final"][self.scored.order[0]])


@dataclass
class PipelineResult:
    """Everything the pipeline computed for one frame (arrays at the input resolution)."""

    frame: RGBDFrame
    instances: Instances
    depth_completed_m: np.ndarray
    depth_source: str
    objects: list[ObjectResult]
    table: TablePlane | None
    chosen_object: int | None
    chosen: Grasp | None
    refusal: Refusal | None
    reasons: list[str]
    plan: Any | None
    timings_s: dict[str, float]
    notes: list[str] = field(default_factory=list)
    depth_source_map: np.ndarray | None = None
    """(H, W) uint8 where each completed depth pixel came from: see :data:`DEPTH_SOURCES`."""
    rejected: list[dict[str, Any]] = field(default_factory=list)
    """Detections the consistency stage dropped: ``box``, ``score``, ``code``, ``reason``, ``stage`` (``precheck``
    or ``model``; see :mod:`transgrasp.shape.consistency`)."""

    @property
    def status(self) -> str:
        return "ok" if self.chosen is not None else "refused"

    @property
    def edge_map(self) -> np.ndarray:
        return self.instances.edge_map

    def to_json(self, depth_scale: float = 1000.0, top_k: int = 20) -> dict[str, Any]:
        """The ``result.json`` document (see the README: status, reasons, chosen, grasps, objects, timings_s)."""
        chosen = None
        if self.chosen is not None and self.chosen_object is not None:
            obj = self.objects[self.chosen_object]
            assert obj.scored is not None  # a chosen grasp always has its scores
            rec = obj.scored.record(int(obj.scored.order[0]))
            chosen = {**rec, "object_index": obj.index}
        grasps: list[dict[str, Any]] = []
        for obj in self.objects:
            if obj.scored is not None:
                grasps.extend({**r, "object_index": obj.index} for r in obj.scored.records(top_k))
        grasps.sort(key=lambda r: -(r["components"].get("final") or -1.0))
        objects = []
        for obj in self.objects:
            entry: dict[str, Any] = {
                "index": obj.index,
                "instance_id": obj.index + 1,
                "label": obj.label,
                "score": obj.score,
                "n_mask_pixels": obj.n_mask_pixels,
                "skipped": obj.skipped,
            }
            if obj.members or obj.source == "depth":
                entry["detections"] = obj.members
                entry["mask_source"] = ("depth" if obj.source == "depth"
                                        else "model" if obj.amodal_mask is not None else "detector")
            if obj.geometry is not None:
                g = obj.geometry
                entry.update(
                    frame=g.frame,
                    centroid_m=g.centroid.tolist(),
                    axis=g.axis.tolist(),
                    radius_m=g.radius,
                    height_m=g.height,
                    axis_method=g.axis_method,
                )
            if obj.model is not None:
                entry["model"] = obj.model.to_dict()
            if isinstance(obj.choice, Refusal):
                entry["refusal"] = obj.choice.to_dict()
            objects.append(entry)
        doc: dict[str, Any] = {
            "status": self.status,
            "reasons": self.reasons if self.status == "refused" else [],
            "chosen": chosen,
            "grasps": grasps,
            "objects": objects,
            "depth_source": self.depth_source,
            "depth_source_share": self._source_share(),
            "rejected": self.rejected,
            "depth_scale": depth_scale,
            "image_size": list(self.frame.shape),
            "timings_s": self.timings_s,
            "notes": self.notes,
        }
        if self.plan is not None:
            doc["plan"] = self.plan.to_dict()
        return doc

    def _source_share(self) -> dict[str, float] | None:
        """Share of the masks' pixels by depth source (None without a source map)."""
        if self.depth_source_map is None or len(self.instances) == 0:
            return None
        sel = self.instances.masks.any(axis=0)
        codes = self.depth_source_map[sel]
        return {name: round(float((codes == k).mean()), 4) for k, name in DEPTH_SOURCES.items()}


def largest_depth_group(depths_m: np.ndarray, gap_m: float) -> np.ndarray:
    """Boolean keep-mask of the largest group of ``depths_m`` with no gap wider than ``gap_m`` inside it.

    Sorting the depths and cutting wherever two neighbours differ by more than ``gap_m`` splits a mask's
    pixels into surfaces at distinct distances; a glass vessel's surface is continuous in depth, so
    the largest group is the vessel and the others are what its mask leaked onto.
    """
    d = np.asarray(depths_m, dtype=np.float64).reshape(-1)
    if d.size == 0:
        return np.zeros(0, bool)
    order = np.argsort(d, kind="stable")
    cuts = np.flatnonzero(np.diff(d[order]) > gap_m) + 1
    bounds = np.concatenate([[0], cuts, [d.size]])
    k = int(np.argmax(np.diff(bounds)))
    keep = np.zeros(d.size, bool)
    keep[order[bounds[k] : bounds[k + 1]]] = True
    return keep


def _box_of(mask: np.ndarray) -> list[float]:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not rows.size:
        return [0.0, 0.0, 0.0, 0.0]
    return [float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)]


class ModelCompleter:
    """The pipeline's depth='model' stage as a completer: ``(rgb, depth_m, edge_map, masks, intrinsics=) -> depth``.

    Fits the bench plane on the raw depth outside the masks, a one-view object model per mask, renders them into
    the masks and completes what no model explains with ``fallback`` — Table II's "one-view models" row.
    """

    needs_intrinsics = True

    def __init__(self, fallback: Literal["classical", "raw"] = "classical") -> None:
        self.pipeline = Pipeline(PipelineConfig(segmentation="given", depth="model", depth_fallback=fallback,
                                                plan=False))

    def __call__(self, rgb: np.ndarray, depth_m: np.ndarray, edge_map: np.ndarray | None = None,
                 masks: np.ndarray | None = None, *, intrinsics: Any) -> np.ndarray:
        from transgrasp.datasets import instances_from_masks

        frame = RGBDFrame(rgb, depth_m, intrinsics, nonfinite="zero")
        m = np.zeros((0, *depth_m.shape), bool) if masks is None else np.asarray(masks, bool)
        inst = instances_from_masks(m)
        with_reasons = self.pipeline(frame, instances=inst) if len(inst) else None
        return depth_m if with_reasons is None else with_reasons.depth_completed_m


def _writes_depth(model: ObjectModel | NoModel | None) -> bool:
    """Whether a model's rendered depth goes into the completed depth: it exists and something places it."""
    return isinstance(model, ObjectModel) and model.placed


class _Timer:
    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - t0


class Pipeline:
    """TransGraspNet end to end.

    >>> pipe = Pipeline.from_pretrained()                   # doctest: +SKIP
    >>> result = pipe(frame)                                # RGBDFrame -> PipelineResult
    >>> result.status, result.chosen                         # doctest: +SKIP

    Args:
        config: stage choices and settings.
        segmenter: callable ``rgb (H, W, 3) uint8 -> Instances`` (needed for segmentation='network').
        completer: object with ``complete(rgb, depth_m, edge_map=, masks=) -> CompletionResult``
            (needed for depth='network').
    """

    def __init__(self, config: PipelineConfig | None = None, *, segmenter: Any = None, completer: Any = None):
        self.config = config or PipelineConfig()
        if self.config.segmentation == "network" and segmenter is None:
            raise InputError("segmentation='network' needs a segmenter; use Pipeline.from_pretrained() or pass one")
        if self.config.depth_stage() == "network" and completer is None:
            raise InputError(
                f"depth={self.config.depth!r} needs a completer (the depth network); use Pipeline.from_pretrained(), "
                "pass one, or choose depth_fallback='classical'"
            )
        self.segmenter = segmenter
        self.completer = completer

    @classmethod
    def from_pretrained(
        cls,
        det_weights: str | Path | None = None,
        depth_weights: str | Path | None = None,
        config: PipelineConfig | None = None,
        device: str = "cpu",
    ) -> Pipeline:
        """Load the shipped networks (or the runs/weights given) for the stages that use them."""
        config = config or PipelineConfig()
        segmenter = completer = None
        if config.segmentation == "network":
            from transgrasp.perception.inference import Segmenter

            segmenter = Segmenter.from_pretrained(det_weights, device=device)
        if config.depth_stage() == "network":
            from transgrasp.depth.inference import Completer

            completer = Completer.from_pretrained(depth_weights, device=device)
        return cls(config, segmenter=segmenter, completer=completer)

    # ---------------------------------------------------------------- stages
    def _segment(self, frame: RGBDFrame, given: Instances | None) -> Instances:
        if self.config.segmentation == "given":
            if given is None:
                raise InputError("segmentation='given' needs instances=... in the call")
            if given.image_size != frame.shape:
                raise InputError(f"given instances are {given.image_size} but the frame is {frame.shape}")
            return given
        if getattr(self.segmenter, "wants_depth", False):  # the RGB-D detector variant (issue 13)
            return self.segmenter(frame.rgb, frame.depth_m, frame.intrinsics)  # type: ignore[no-any-return]
        return self.segmenter(frame.rgb)  # type: ignore[no-any-return]

    def _complete(
        self, frame: RGBDFrame, inst: Instances, given: np.ndarray | None, notes: list[str],
        objects: list[ObjectResult],
    ) -> tuple[np.ndarray, np.ndarray]:
        """The completed depth (H, W) metres and its per-pixel source map (codes in :data:`DEPTH_SOURCES`)."""
        mode = self.config.depth_stage()
        raw = frame.depth_m
        if mode == "raw":
            depth = raw
        elif mode == "given":
            if given is None:
                raise InputError(f"depth={self.config.depth!r} needs depth_m=... in the call")
            depth = np.asarray(given, dtype=np.float32)
            if depth.shape != frame.shape:
                raise InputError(f"given depth is {depth.shape} but the frame is {frame.shape}")
            depth, _ = validate_depth_m(depth, name="given depth_m")  # a second input: checked where it enters
        elif self.config.depth == "model" and len(inst) and all(_writes_depth(o.model) for o in objects):
            depth = raw  # every mask is explained by its model (below): there is nothing left to fill
        else:
            masks = inst.masks if len(inst) else None
            if self.config.depth == "model" and masks is not None:
                # only the masks without a placed model need the fallback
                masks = masks[[not _writes_depth(o.model) for o in objects]]
            if mode == "classical":
                from transgrasp.depth.classical import ClassicalCompleter

                depth = ClassicalCompleter().fill(frame, masks=masks)
            else:
                result = self.completer.complete(frame.rgb, raw, edge_map=inst.edge_map, masks=masks)
                notes.extend(result.notes)
                depth = result.depth_m
        source = np.where(raw > 0, 1, 0).astype(np.uint8)
        source[(depth > 0) & ((raw <= 0) | (depth != raw))] = 3
        if self.config.depth == "model":
            depth = np.array(depth, dtype=np.float32, copy=True)
            for obj in objects:
                if not isinstance(obj.model, ObjectModel):
                    continue
                if not obj.model.placed:
                    notes.append(f"object {obj.index}: its model's distance is unchecked (foot hidden, too few returns "
                                 f"on it): its mask's depth comes from the {self.config.depth_fallback} fill")
                    continue
                mask = inst.masks[obj.index]
                rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
                x0, y0, x1, y1 = box
                crop_mask = mask[y0:y1, x0:x1]
                # the model's depth at the mask's pixels alone (its render on the whole box, where only these are
                # used, cast up to twice the rays: a lying model's box is mostly bench)
                mv, mu = np.nonzero(crop_mask)
                t = obj.model.depth_along(pixel_rays(mu + x0, mv + y0, frame.intrinsics))
                d_model = np.zeros(crop_mask.shape, np.float32)
                d_model[mv, mu] = np.where(np.isfinite(t), t, 0.0).astype(np.float32)
                crop_sel = d_model > 0
                if not crop_sel.any():
                    continue
                # mask pixels the solid does not reach (a nozzle, a handle, the mask's own slack) take the depth of
                # the nearest modelled pixel: the object's own surface is a better guess than a fill from returns
                # that see through it
                _, (iy, ix) = ndimage.distance_transform_edt(~crop_sel, return_indices=True)
                depth[y0:y1, x0:x1][crop_mask] = d_model[iy, ix][crop_mask]
                source[y0:y1, x0:x1][crop_mask] = 2
        source[depth <= 0] = 0
        return depth, source

    def _object_cloud(
        self, completed: RGBDFrame, mask: np.ndarray, table: TablePlane | None = None
    ) -> tuple[PointCloud | None, str | None]:
        """The object's points and normals from the pixels of its (eroded) mask in the ``completed`` frame
        (the input frame with the completed depth: :meth:`RGBDFrame.with_depth`).

        Pixels that cannot be the object are dropped first: points below the table plane, and
        depths separated from the mask's largest depth group by more than ``depth_gap_m``
        (see :func:`largest_depth_group`).

        Image-space normals come from the kept pixels only (their neighbours outside the mask or
        dropped are treated as missing, so one-sided differences are used at the border).
        """
        from transgrasp.core.io import cv2

        cfg = self.config
        if not mask.any():
            return None, "the mask is empty"
        # everything below runs on the mask's bounding box (plus a margin) with the intrinsics shifted to
        # the crop: the same numbers as on the whole frame, at a fraction of the cost
        H, W = completed.shape
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        y0, y1 = max(rows[0] - 3, 0), min(rows[-1] + 4, H)
        x0, x1 = max(cols[0] - 3, 0), min(cols[-1] + 4, W)
        window = completed.cropped(x0, y0, x1 - x0, y1 - y0)
        crop = window.depth_m
        m = mask[y0:y1, x0:x1]
        if cfg.mask_erosion_px > 0:
            k = 2 * cfg.mask_erosion_px + 1
            eroded = cv2().erode(m.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
            if eroded.sum() >= cfg.min_object_points:
                m = eroded
        valid = m & (crop > 0)
        if table is not None and cfg.below_table_m > 0 and valid.any():
            keep = table.height_of(backproject(window, mask=valid)) >= -cfg.below_table_m
            valid[valid] = keep
        if cfg.depth_gap_m > 0 and valid.any():
            valid[valid] = largest_depth_group(crop[valid], cfg.depth_gap_m)
        if valid.sum() < cfg.min_object_points:
            return None, (
                f"only {int(valid.sum())} pixels with depth inside the mask (need {cfg.min_object_points}); "
                "the depth there is missing — a grasp cannot be checked"
            )
        if cfg.normals == "knn":
            return PointCloud(backproject(window, mask=valid), None, "cam").with_knn_normals(k=16), None
        # the depth outside the kept pixels is zeroed so no normal straddles a dropped pixel
        normals = normals_from_depth(window.with_depth(np.where(valid, crop, 0).astype(np.float32)))
        sel = valid & np.isfinite(normals).all(axis=-1)
        if sel.sum() < cfg.min_object_points:
            return None, f"only {int(sel.sum())} pixels inside the mask have a defined surface normal"
        pts = backproject(window, mask=sel)
        return PointCloud(pts, normals[sel].astype(np.float64), "cam"), None

    def _verify_active(self, target: int | None) -> bool:
        """Whether the consistency stage runs: on the detector's masks ('auto') or every mask ('on'), and not when a
        target was named (the caller's indices must stay as they are)."""
        mode = self.config.verify.mode
        return target is None and (mode == "on" or (mode == "auto" and self.config.segmentation == "network"))

    def _fit_models(
        self, frame: RGBDFrame, inst: Instances, objects: list[ObjectResult], table: TablePlane | None,
        target: int | None, notes: list[str],
    ) -> tuple[Instances, list[ObjectResult], list[dict[str, Any]]]:
        """A one-view object model per mask (see :mod:`transgrasp.shape`), or the reason there is none; for the
        detector's masks the consistency stage (:mod:`transgrasp.shape.consistency`: mask-only pre-check, models,
        duplicates and fragments merged, what no vessel on the bench could make dropped, masks repaired by the
        models' silhouettes). Returns ``(instances, objects, rejected)``, re-indexed when something changed."""
        cfg = self.config
        if cfg.object_model == "off" or not cfg.shape.enabled:
            return inst, objects, []
        if table is None:
            for obj in objects:
                obj.model = NoModel("no support plane was found, and a one-view model stands on one", "no_plane")
            return inst, objects, []

        # every mask's occluders are the other masks; merging fragments leaves the union of all masks as it is
        occupied = np.asarray(inst.masks.any(axis=0), dtype=bool)

        active = self._verify_active(None)
        if active and target is not None:
            notes.append("a target was named: the consistency stage kept every detection as it is")
            active = False
        # the detector's masks may be pieces of one vessel: a touching one above is no object behind it
        shape_cfg = replace(cfg.shape, behind_free=False) if active else cfg.shape

        def fit(mask: np.ndarray, occupied: np.ndarray = occupied) -> ObjectModel | NoModel:
            others = occupied & ~mask
            return fit_object_model(mask, frame.intrinsics, table, depth_m=frame.depth_m,
                                    occluders=others if others.any() else None, cfg=shape_cfg)
        if not active or (len(inst) == 0 and not cfg.verify.recover):
            for obj in objects:
                obj.model = fit(inst.masks[obj.index])
            return inst, objects, []
        kept, rejected, stage_notes = run_consistency(
            inst.masks, inst.scores, inst.labels, fit, frame.depth_m, frame.intrinsics,
            (np.asarray(table.normal), float(table.offset_m)), cfg.verify, occupied=occupied)
        notes.extend(stage_notes)
        if not rejected and all(len(d.members) == 1 and not d.repaired and d.source == "detector" for d in kept):
            for obj, d in zip(objects, kept, strict=True):
                obj.model, obj.members = d.model, d.members
            return inst, objects, []
        new_masks = np.stack([d.mask for d in kept]) if kept else np.zeros((0, *inst.image_size), bool)
        inst = Instances(np.array([_box_of(m) for m in new_masks], dtype=np.float32).reshape(-1, 4),
                         np.array([d.label for d in kept], dtype=np.int64),
                         np.array([d.score for d in kept], dtype=np.float32), new_masks, inst.edge_map)
        objects = []
        for k, d in enumerate(kept):
            o = ObjectResult(k, d.label, d.score, int(d.mask.sum()), model=d.model, members=d.members,
                             amodal_mask=d.amodal, source=d.source)
            objects.append(o)
        return inst, objects, rejected

    def _fit_table(self, points: np.ndarray, frame: RGBDFrame, notes: list[str]) -> TablePlane:
        """The support plane from the background cloud: RANSAC (a wall or distractors don't tilt it), normal
        toward the camera; with a ``T_base_cam`` the plane must lie within 30 degrees of the base's horizontal."""
        up = None if frame.T_base_cam is None else frame.T_base_cam.rotation[2, :]  # base z in the camera frame
        normal, offset, inliers = fit_plane_ransac(points, threshold_m=0.005, seed=self.config.seed, up_hint=up)
        if offset < 0:  # height(p) = normal . p + offset: the camera (the origin) is above the table
            normal, offset = -normal, -offset
        share = float(inliers.mean())
        if share < 0.2:
            notes.append(f"the fitted table plane holds only {100 * share:.0f}% of the background points")
        return TablePlane(normal, offset, "cam")

    # ------------------------------------------------------------------ call
    def __call__(
        self,
        frame: RGBDFrame,
        *,
        instances: Instances | None = None,
        depth_m: np.ndarray | None = None,
        candidates: GraspGroup | dict[int, GraspGroup] | None = None,
        target: int | None = None,
        liquids: dict[int, tuple[Any, float]] | None = None,
        table: TablePlane | None = None,
    ) -> PipelineResult:
        """Run every stage on ``frame``.

        Args:
            frame: the observation (camera frame "cam").
            instances: for segmentation='given'.
            depth_m: for depth='given' (H, W) metres.
            candidates: for candidates='given': one GraspGroup (each grasp's object_id = instance
                index) or {instance index: GraspGroup}, in the camera frame.
            target: 0-based instance index to grasp (only it is grasp-checked, the other objects are only
                located); default: every object is checked and the one with the best S_final is chosen.
            liquids: optional {instance index: (labware vessel, fill fraction)} when the operator knows
                what a vessel holds: the centroid term then uses the liquid-aware centre of mass and the
                plan is slosh-checked (its transport slowed to keep the spill margin).
            table: the support plane in the camera frame when it is known (e.g. from a calibrated
                ``T_base_cam`` and the bench height); default: fitted to the depth outside the masks.
        """
        if not isinstance(frame, RGBDFrame):
            raise InputError(f"the pipeline takes an RGBDFrame, got {type(frame).__name__}")
        cfg = self.config
        timer = _Timer()
        notes: list[str] = []
        reasons: list[str] = []
        with timer.stage("segmentation"):
            inst = self._segment(frame, instances)
        objects = [
            ObjectResult(i, int(inst.labels[i]), float(inst.scores[i]), int(inst.masks[i].sum()))
            for i in range(len(inst))
        ]
        if table is not None and table.frame != "cam":
            raise InputError(f"table plane must be in the camera frame 'cam', got {table.frame!r}")
        # with nothing detected the consistency stage may still recover a vessel from the depth
        recovering = cfg.verify.recover and self._verify_active(target)
        if len(inst) == 0 and not recovering:
            reasons.append("no glassware detected in the frame")
        rejected: list[dict[str, Any]] = []
        if not (frame.depth_m > 0).any() and cfg.depth_stage() != "given":
            reasons.append("the depth image has no valid pixel (all 0 = missing); check the depth file and its scale")
        if not reasons:
            with timer.stage("table"):
                # the bench is what the sensor sees best: fit it on the raw depth outside every mask
                background = (frame.depth_m > 0) & ~inst.masks.any(axis=0)
                if table is None and background.sum() >= 200:
                    try:
                        table = self._fit_table(backproject(frame, mask=background), frame, notes)
                    except InputError as exc:
                        notes.append(f"no table plane fitted ({exc}); table collisions not checked")
                elif table is None:
                    notes.append("too little background depth to fit the table plane; table collisions not checked")
            with timer.stage("models"):
                inst, objects, rejected = self._fit_models(frame, inst, objects, table, target, notes)
            if len(inst) == 0:
                reasons.append("no glassware detected in the frame" + (
                    "; none was kept by the consistency stage or recovered from the depth" if recovering else ""))
        with timer.stage("depth"):
            depth, source_map = self._complete(frame, inst, depth_m, notes, objects)
        if not (depth > 0).any() and not reasons:
            reasons.append("the completed depth has no valid pixel; check the depth file and its scale")
        scene_points = np.zeros((0, 3))
        if not reasons:
            with timer.stage("geometry"):
                rng = np.random.default_rng(cfg.seed)
                completed = frame.with_depth(depth, name="completed depth")
                scene_points = backproject(completed)
                if len(scene_points) > cfg.max_scene_points:
                    scene_points = scene_points[rng.choice(len(scene_points), cfg.max_scene_points, replace=False)]
                up = table.normal if table is not None else None
                extra = []
                for obj in objects:
                    if isinstance(obj.model, ObjectModel):
                        # the model's whole surface: its unseen back is an obstacle for the other objects' grasps
                        pts, nrm = obj.model.surface(step_m=cfg.model_surface_step_m)
                        obj.cloud = PointCloud(pts, nrm, "cam")
                        obj.geometry = obj.model.to_geometry()
                        extra.append(pts)
                        continue
                    cloud, why = self._object_cloud(completed, inst.masks[obj.index], table)
                    if cloud is None:
                        obj.skipped = why
                        continue
                    obj.cloud = cloud
                    try:
                        obj.geometry = fit_object_frame(cloud, up_hint=up, min_points=cfg.min_object_points)
                    except InputError as exc:
                        obj.skipped = f"object frame could not be fitted: {exc}"
                if extra:
                    scene_points = np.concatenate([scene_points, *extra])
            for obj in objects:
                if obj.geometry is None or obj.cloud is None:
                    continue
                if target is not None and obj.index != target:
                    continue  # the caller named the object: the others are located but not grasp-checked
                if cfg.refuse_unplaced and isinstance(obj.model, ObjectModel) and not obj.model.placed:
                    obj.skipped = ("its model's distance is unchecked (the foot is hidden and too few returns lie on "
                                   "it): a grasp there would be a guess along the line of sight")
                    continue
                with timer.stage("candidates"):
                    if cfg.candidates == "given":
                        cands = self._given_candidates(candidates, obj.index)
                    else:
                        cands = sample_antipodal_grasps(
                            obj.cloud,
                            cfg.sampler,
                            scene_points=scene_points,
                            table=table,
                            object_id=obj.index,
                            geometry=obj.geometry,
                        )
                with timer.stage("refine"):
                    com = None
                    if liquids is not None and obj.index in liquids:
                        vessel, fill = liquids[obj.index]
                        com = vessel_com(obj.geometry, vessel, fill)
                    model = obj.model if isinstance(obj.model, ObjectModel) else None
                    obj.scored = score_grasps(
                        cands, obj.cloud, obj.geometry, cfg.refine, scene_points=scene_points, table=table, com=com,
                        contact_observed=None if model is None else model.observed,
                        model_quality=None if model is None else model.quality,
                    )
                    obj.choice = obj.scored.choose()
        chosen_object = self._pick_target(objects, target, reasons, min_agree=cfg.shape.min_agree)
        chosen = objects[chosen_object].chosen if chosen_object is not None else None
        refusal = None
        if chosen is None and not reasons:
            refusal = self._combined_refusal(objects, target)
            reasons.append(refusal.message)
        plan = None
        if chosen is not None and cfg.plan:
            with timer.stage("plan"):
                liquid = None if liquids is None or chosen_object is None else liquids.get(chosen_object)
                plan, plan_error = self._plan(frame, chosen, notes, liquid)
            if plan_error is not None:
                # a grasp the arm cannot reach safely is not returned
                reasons.append(plan_error)
                chosen = None
        timings = {k: round(v, 6) for k, v in timer.timings.items()}
        timings["total"] = round(sum(timer.timings.values()), 6)
        return PipelineResult(
            frame=frame,
            instances=inst,
            depth_completed_m=depth,
            depth_source=cfg.depth if cfg.depth != "model" else f"model+{cfg.depth_fallback}",
            objects=objects,
            table=table,
            chosen_object=chosen_object if chosen is not None else None,
            chosen=chosen,
            refusal=refusal,
            reasons=reasons,
            plan=plan,
            timings_s=timings,
            notes=notes,
            depth_source_map=source_map,
            rejected=rejected,
        )

    @staticmethod
    def _given_candidates(candidates: GraspGroup | dict[int, GraspGroup] | None, index: int) -> GraspGroup:
        if candidates is None:
            raise InputError("candidates='given' needs candidates=... in the call")
        if isinstance(candidates, dict):
            return candidates.get(index, GraspGroup(frame="cam"))
        if candidates.frame != "cam":
            raise InputError(f"given candidates must be in the camera frame 'cam', got {candidates.frame!r}")
        sel = candidates.object_ids == index
        return candidates[np.nonzero(sel)[0]]  # type: ignore[return-value]

    @staticmethod
    def _pick_target(
        objects: list[ObjectResult], target: int | None, reasons: list[str], min_agree: int = 0
    ) -> int | None:
        """The named target, else the object with the best chosen grasp — among the objects whose place the sensor
        confirms first: a one-view model that fewer than ``min_agree`` depth returns agree with stands where the
        silhouette and the bench put it, and along the line of sight that is the weak direction (3–10 mm on
        Tracebot; 69 mm on the demo's 10 ml cylinder, whose foot the mask left out: its perfect side grasp closed
        beside the glass in the twin). Such an object is still grasped when nothing better is there."""
        if target is not None:
            if not 0 <= target < len(objects):
                reasons.append(
                    f"target {target} is not a detected object (found {len(objects)}: 0..{len(objects) - 1})"
                )
                return None
            return target
        def confirmed(o: ObjectResult) -> bool:
            return not isinstance(o.model, ObjectModel) or o.model.n_agree >= min_agree

        ranked = sorted((o for o in objects if o.chosen is not None),
                        key=lambda o: (not confirmed(o), -o.best_final_score()))
        return ranked[0].index if ranked else None

    @staticmethod
    def _combined_refusal(objects: list[ObjectResult], target: int | None) -> Refusal:
        pool = [objects[target]] if target is not None else objects
        counts: dict[str, int] = {}
        n = 0
        skipped = 0
        for obj in pool:
            if isinstance(obj.choice, Refusal):
                n += obj.choice.n_candidates
                for k, v in obj.choice.reasons.items():
                    counts[k] = counts.get(k, 0) + v
            elif obj.skipped:
                skipped += 1
        if skipped:
            counts["object_skipped"] = skipped
        parts = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))
        msg = f"no candidate passed the safety gates on {len(pool)} object(s), {n} candidates ({parts or 'none'})"
        return Refusal(reasons=counts, n_candidates=n, message=msg)

    def _plan(
        self, frame: RGBDFrame, grasp: Grasp, notes: list[str], liquid: tuple[Any, float] | None = None
    ) -> tuple[Any, str | None]:
        """``(plan, None)``, ``(None, None)`` without T_base_cam, or ``(None, reason)`` when unreachable."""
        if frame.T_base_cam is None:
            notes.append("no T_base_cam given: the grasp is in the camera frame and no plan was made")
            return None, None
        from transgrasp.execution import UnreachablePlanError, plan_pick_and_place

        T_base_grasp = frame.T_base_cam @ grasp.pose(grasp_frame="grasp")
        execution = self.config.execution
        if execution.plan.open_width_m is None:
            # the fingers open to the width the collision gate checked them at: opened to the full stroke they
            # sweep space beside a crowded vessel that no test cleared (in the twin they pushed neighbours)
            execution = replace(execution, plan=replace(execution.plan, open_width_m=float(grasp.width)))
        try:
            vessel, fill = liquid if liquid is not None else (None, None)
            plan = plan_pick_and_place(
                T_base_grasp, execution, grasp_depth_m=grasp.depth, vessel=vessel, fill=fill
            )
            return plan, None
        except UnreachablePlanError as exc:
            return None, f"the chosen grasp cannot be executed: {exc}"
