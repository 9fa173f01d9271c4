"""Our synthetic dataset (``transgrasp synth``) as real-frame benchmark frames: :func:`synthetic_frames`.

:func:`transgrasp.datasets.real.load_real` dispatches here for a synthetic root (sample folders
``<sample_id>/`` holding ``meta.json``, ``depth_raw.png``, ``instances.png``, ...; see
:mod:`transgrasp.datasets.synthetic`), for a merged root whose samples sit one folder deeper
(``<shard>/<sample_id>/``), or for one sample folder. Each sample becomes a
:class:`~transgrasp.datasets.real.RealSample`, so that ``transgrasp eval real`` reports the same table on
held-out synthetic clutter as on the real captures.

What a sample gives
-------------------
* ``frame``: ``rgb.png`` + the *raw* sensor-model depth ``depth_raw.png`` (metres, 0 = no return) + the
  intrinsics of ``meta.json`` — what the pipeline would see on the robot.
* ``masks``: the instance masks of ``instances.png`` of the **transparent** objects only (the glassware
  the pipeline is meant to grasp), in object-id order; objects with no visible pixel are left out.
  Opaque distractors (``transparent: false``, category ``distractor``) are not true objects: a predicted
  mask on one is an unmatched prediction and so counts as a false positive (or as a fragment when it lies
  mostly inside a true vessel), exactly as a detection on a non-glass object in a real frame would. Their
  ids and pixel counts are listed in ``meta["opaque_objects"]``.
* ``depth_gt_m``: ``depth_gt.png`` over the whole frame (the renderer's depth of the first surface).
* ``truths``: ``T_cam_obj = inv(T_world_cam) @ T_world_obj``; the labware object frame has its origin at
  the outer bottom centre with +z along the axis (:mod:`transgrasp.labware`), so ``axis_cam`` is the
  object's +z seen in the camera — up, away from the bench, for a standing vessel; for one lying on its
  side (``upright: false``) it runs base to mouth, near-horizontal (the scores use axis *lines*, so its
  sign does not matter) — and ``centre_cam`` is the axis point at mid-height. Radius and profile come from
  the recorded vessel (``meta["objects"][k]["vessel"]``, rebuilt with
  :class:`transgrasp.labware.Vessel`, a few ms): ``radius_m`` = the median outer radius over 10–90 % of the
  height (the Tracebot reader's definition), ``radius_profile_m`` = the outer radius on a height grid.
  Without a vessel record: ``dims.outer_diameter_m / 2`` and ``dims.height_m``, no profile.
* ``support_plane``: the bench is the world plane z = 0, +z up (:mod:`transgrasp.synth.scene`), so in the
  camera ``normal = R_world_cam^T [0, 0, 1]`` and ``offset = t_world_cam[2]``.

These are held-out synthetic frames: evaluate on them, never train or tune on the same samples.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.transform import RigidTransform
from transgrasp.datasets.real_sample import ObjectTruth, RealFrames, RealSample
from transgrasp.datasets.synthetic import list_samples, read_sample
from transgrasp.geometry.plane import TablePlane

__all__ = ["PROFILE_SAMPLES", "SYNTHETIC_LAYOUT", "is_synthetic_root", "is_synthetic_sample", "synthetic_frames",
           "synthetic_sample", "synthetic_source"]

SYNTHETIC_LAYOUT = "a TransGrasp synthetic dataset (`transgrasp synth`: DIR/<sample_id>/ with meta.json, rgb.png, " \
    "depth_raw.png, depth_gt.png, instances.png) or one of its sample folders"
"""The layout in one line (for :data:`transgrasp.datasets.real.REAL_LAYOUTS`)."""

PROFILE_SAMPLES = 49
"""Heights (bottom to rim, evenly spaced) at which ``radius_profile_m`` samples the vessel's outer radius."""

_WORLD_UP = np.array([0.0, 0.0, 1.0])
_MARKERS = ("meta.json", "depth_raw.png", "instances.png")


def is_synthetic_sample(path: Path) -> bool:
    """Whether ``path`` is one sample folder of our synthetic format (cheap: file names only)."""
    return all((path / f).is_file() for f in _MARKERS)


def _sample_dirs(path: Path) -> list[str]:
    return [s for s in list_samples(path) if is_synthetic_sample(path / s)]


def is_synthetic_root(path: Path) -> bool:
    """Whether ``path`` holds sample folders (or, merged, shard folders of them); stops at the first found."""
    for child in path.iterdir():
        if not child.is_dir() or child.name.startswith("."):
            continue
        if is_synthetic_sample(child):
            return True
    return bool(_shard_ids(path, first_only=True))


def _shard_ids(path: Path, first_only: bool = False) -> list[str]:
    ids: list[str] = []
    for child in sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if is_synthetic_sample(child):
            continue
        sub = [s for s in list_samples(child) if is_synthetic_sample(child / s)]
        ids += [f"{child.name}/{s}" for s in sub]
        if first_only and ids:
            break
    return ids


def synthetic_source(meta: Mapping[str, Any]) -> str:
    """The citation line of one sample: ``"TransGrasp synthetic (seed 4242, clutter)"``."""
    bits = [f"seed {meta['seed']}" if "seed" in meta else "seed unknown"]
    if meta.get("scenario"):
        bits.append(str(meta["scenario"]))
    digest = (meta.get("generator") or {}).get("config_digest") if isinstance(meta.get("generator"), Mapping) else None
    if digest:
        bits.append(f"config {digest}")
    return f"TransGrasp synthetic ({', '.join(bits)})"


def synthetic_frames(path: str | Path) -> RealFrames:
    """The samples of a synthetic dataset root (or of one sample folder) as :class:`RealFrames`.

    Frames are named ``synthetic/<sample_id>`` and read lazily (see the module docstring for what each
    holds).

    Raises:
        InputError: no sample folder under ``path``.
    """
    path = Path(path)
    if is_synthetic_sample(path):
        root, ids = path.parent, [path.name]
    else:
        root, ids = path, _sample_dirs(path) or _shard_ids(path)
    if not ids:
        raise InputError(f"{path} holds no synthetic sample folder; expected {SYNTHETIC_LAYOUT}")
    first = json.loads((root / ids[0] / "meta.json").read_text())
    source = synthetic_source(first)

    def load(i: int) -> RealSample:
        return synthetic_sample(root, ids[i])

    return RealFrames([f"synthetic/{sid}" for sid in ids], load, "synthetic", source)


def synthetic_sample(root: str | Path, sample_id: str) -> RealSample:
    """One sample folder ``root/<sample_id>/`` as a :class:`RealSample` (see the module docstring)."""
    s = read_sample(root, sample_id)
    assert s.intrinsics is not None and s.depth_raw_m is not None  # our reader always gives both
    meta = s.meta
    objects = {int(o["id"]): o for o in meta.get("objects", [])}
    ids = np.asarray(s.object_ids, dtype=np.int64)
    transparent = np.asarray(s.transparent, dtype=bool)
    T_world_cam = None
    if meta.get("T_world_cam") is not None:
        T_world_cam = RigidTransform.from_matrix(np.asarray(meta["T_world_cam"], float), "cam", "world")
    names: list[str] = []
    truths: list[ObjectTruth] = []
    for oid, label in zip(ids[transparent], np.asarray(s.label_names, dtype=object)[transparent]):
        obj = objects[int(oid)]
        name = f"{int(oid):03d}_{obj.get('catalogue_name') or obj.get('catalogue') or label}"
        names.append(name)
        truths.append(_truth(name, obj, T_world_cam))
    support = None
    if T_world_cam is not None:
        # height above the bench (world z = 0): z_world(p_cam) = (R^T e_z) . p_cam + t_z
        support = TablePlane(T_world_cam.rotation.T @ _WORLD_UP, float(T_world_cam.translation[2]), "cam")
    opaque = [{"id": int(i), "category": str(c), "pixels": int(m.sum())}
              for i, c, m, t in zip(ids, s.label_names, s.masks, transparent) if not t]
    return RealSample(
        name=f"synthetic/{sample_id}",
        frame=RGBDFrame(s.rgb, s.depth_raw_m, s.intrinsics),
        masks=s.masks[transparent],
        object_names=tuple(names),
        depth_gt_m=s.depth_gt_m,
        truths=tuple(truths),
        support_plane=support,
        source=synthetic_source(meta),
        meta={
            "layout": "synthetic",
            "folder": str(Path(root) / sample_id),
            "sample_id": sample_id,
            "object_ids": [int(i) for i in ids[transparent]],
            "opaque_objects": opaque,
            "depth": "depth_raw.png (sensor model)",
            "depth_gt": "depth_gt.png (rendered, whole frame)",
            "scenario": meta.get("scenario"),
            "seed": meta.get("seed"),
        },
    )


def _truth(name: str, obj: Mapping[str, Any], T_world_cam: RigidTransform | None) -> ObjectTruth:
    """The truth of one transparent meta object (fields None where the meta lacks them)."""
    radius, height, profile = _size(obj)
    if T_world_cam is None or obj.get("T_world_obj") is None:
        return ObjectTruth(name, radius_m=radius, height_m=height, radius_profile_m=profile)
    T_world_obj = RigidTransform.from_matrix(np.asarray(obj["T_world_obj"], float), "obj", "world")
    T_cam_obj = T_world_cam.inverse() @ T_world_obj
    centre = None if height is None else T_cam_obj.apply(np.array([0.0, 0.0, height / 2]))
    return ObjectTruth(
        name,
        T_cam_obj=T_cam_obj,
        axis_cam=T_cam_obj.apply_vectors(np.array([0.0, 0.0, 1.0])),
        centre_cam=centre,
        radius_m=radius,
        height_m=height,
        radius_profile_m=profile,
    )


def _size(obj: Mapping[str, Any]) -> tuple[float | None, float | None, np.ndarray | None]:
    """``(radius_m, height_m, radius_profile_m)`` from the vessel record, else from ``dims``."""
    vessel = obj.get("vessel")
    if isinstance(vessel, Mapping):
        from transgrasp.labware.vessel import Vessel  # lazily: only a synthetic benchmark needs labware here

        try:
            v = Vessel.from_dict(vessel)
        except InputError:
            v = None
        if v is not None:
            z = np.linspace(0.0, v.height_m, PROFILE_SAMPLES)
            r = np.asarray(v.outer_radius_at(z), dtype=np.float64)
            body = (z >= 0.1 * v.height_m) & (z <= 0.9 * v.height_m)
            return float(np.median(r[body])), float(v.height_m), np.c_[z, r]
    dims = obj.get("dims") or {}
    radius = dims.get("outer_diameter_m")
    height = dims.get("height_m")
    return (None if radius is None else float(radius) / 2, None if height is None else float(height), None)
