"""Imported candidates -> our :class:`~transgrasp.core.grasp.GraspGroup` (frame "cam").

* graspnetAPI / GraspNet-1Billion ``.npy``: (N, 17) rows, the layout we use; scores are
  normalised to [0, 1] (GraspNet confidences can exceed 1).
* Contact-GraspNet ``.npz`` (``np.savez(..., pred_grasps_cam=..., scores=..., contact_pts=...)``):
  4x4 poses ``T_cam_gripper`` whose frame is the Panda hand's: **z = approach, x = closing
  (the "base direction" from one contact to the other), y = z × x, origin at the base of the
  gripper**; the contact baseline — where our grasp centre sits — is ``gripper_depth_m =
  0.1034`` along z from the origin (``t = contact + w/2·x − 0.1034·z`` in their
  ``build_6d_grasp``). So ``R_ours = [z, x, y]_cgn`` and ``t_ours = t_cgn + 0.1034·z``.
  Widths come from ``gripper_openings`` when present, else ``default_width_m``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.grasp import GRASP_ARRAY_LEN, GraspGroup
from transgrasp.grasp.refine import normalise_scores

__all__ = [
    "CGN_GRIPPER_DEPTH_M",
    "from_contact_graspnet_poses",
    "from_graspnet",
    "load_contact_graspnet_npz",
    "to_contact_graspnet_poses",
]

CGN_GRIPPER_DEPTH_M = 0.1034
"""Contact-GraspNet's distance from the gripper frame origin to the contact baseline (Panda hand)."""


def from_graspnet(source: str | Path | np.ndarray, *, frame: str = "cam", normalise: bool = True) -> GraspGroup:
    """A graspnetAPI (N, 17) array or ``.npy`` file as a GraspGroup, scores mapped to [0, 1]."""
    if isinstance(source, (str, Path)):
        group = GraspGroup.from_npy(source, frame=frame)
    else:
        arr = np.asarray(source, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != GRASP_ARRAY_LEN:
            raise InputError(f"graspnetAPI grasps are (N, {GRASP_ARRAY_LEN}) arrays, got shape {arr.shape}")
        group = GraspGroup(arr.copy(), frame=frame)
    if normalise and len(group):
        group = group.copy()
        group.scores = normalise_scores(group.scores)
    return group


def from_contact_graspnet_poses(
    poses: np.ndarray,
    scores: np.ndarray | None = None,
    widths_m: np.ndarray | float = 0.08,
    *,
    gripper_depth_m: float = CGN_GRIPPER_DEPTH_M,
    depth_m: float = 0.005,
    height_m: float = 0.02,
    object_ids: np.ndarray | int = -1,
    frame: str = "cam",
) -> GraspGroup:
    """Contact-GraspNet (N, 4, 4) ``T_cam_gripper`` poses -> GraspGroup.

    Args:
        poses: (N, 4, 4) homogeneous poses (z approach, x closing, origin at the gripper base).
        scores: (N,) confidences (normalised to [0, 1]); zeros when None.
        widths_m: (N,) or scalar opening.
        gripper_depth_m: origin-to-contact-baseline distance of their gripper model.
        depth_m: our fingertip depth beyond the centre (their contacts sit near the fingertips).
    """
    T = np.asarray(poses, dtype=np.float64)
    if T.ndim == 2 and T.shape == (4, 4):
        T = T[None]
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InputError(f"Contact-GraspNet poses must be (N, 4, 4), got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError("Contact-GraspNet poses contain NaN/inf")
    n = T.shape[0]
    R_cgn = T[:, :3, :3]
    R = R_cgn[:, :, [2, 0, 1]]  # columns (approach, closing, height) = (z, x, y) of theirs
    t = T[:, :3, 3] + gripper_depth_m * R_cgn[:, :, 2]
    s = np.zeros(n) if scores is None else normalise_scores(np.asarray(scores, dtype=np.float64).reshape(-1))
    if s.shape != (n,):
        raise InputError(f"got {s.shape[0]} scores for {n} poses")
    w = np.broadcast_to(np.asarray(widths_m, dtype=np.float64), (n,)) if np.ndim(widths_m) == 0 else np.asarray(
        widths_m, dtype=np.float64).reshape(-1)
    if w.shape != (n,):
        raise InputError(f"got {w.shape[0]} widths for {n} poses")
    return GraspGroup.from_poses(R, t, widths_m=w, scores=s, heights_m=height_m, depths_m=depth_m,
                                 object_ids=object_ids, frame=frame)


def to_contact_graspnet_poses(grasps: GraspGroup, *, gripper_depth_m: float = CGN_GRIPPER_DEPTH_M) -> np.ndarray:
    """Inverse of :func:`from_contact_graspnet_poses`: (N, 4, 4) poses in their convention."""
    R = grasps.rotations
    T = np.tile(np.eye(4), (len(grasps), 1, 1))
    T[:, :3, :3] = R[:, :, [1, 2, 0]]  # (x closing, y height, z approach)
    T[:, :3, 3] = grasps.translations - gripper_depth_m * R[:, :, 0]
    return T


def _entries(value: Any, key: str) -> dict[Any, np.ndarray]:
    """An npz entry that is either a plain array or a pickled {segment_id: array} dict."""
    if isinstance(value, np.ndarray) and value.dtype == object and value.shape == ():
        value = value.item()
    if isinstance(value, dict):
        return {k: np.asarray(v) for k, v in value.items()}
    return {-1: np.asarray(value)}


def load_contact_graspnet_npz(
    path: str | Path,
    *,
    segment: int | None = None,
    default_width_m: float = 0.08,
    allow_pickle: bool = False,
    gripper_depth_m: float = CGN_GRIPPER_DEPTH_M,
    frame: str = "cam",
) -> GraspGroup:
    """Read Contact-GraspNet's ``predictions_*.npz``.

    Their ``inference.py`` saves dicts keyed by segment id, which numpy stores pickled: such
    files load only with ``allow_pickle=True`` (do that for files you produced yourself; a
    pickle can run code). Plain-array files (``pred_grasps_cam`` (N,4,4), ``scores`` (N,),
    optional ``gripper_openings`` (N,)) load without it.

    Args:
        segment: keep only this segment id (all segments when None; ids go to ``object_id``).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"Contact-GraspNet file not found: {path}")
    try:
        data = np.load(path, allow_pickle=allow_pickle)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable .npz ({exc})") from exc
    with data:
        if "pred_grasps_cam" not in data.files:
            raise InputError(
                f"{path}: no 'pred_grasps_cam' entry (found {data.files}); is this Contact-GraspNet output?"
            )
        try:
            poses = _entries(data["pred_grasps_cam"], "pred_grasps_cam")
            scores = _entries(data["scores"], "scores") if "scores" in data.files else {}
            widths = _entries(data["gripper_openings"], "gripper_openings") if "gripper_openings" in data.files else {}
        except ValueError as exc:
            raise InputError(
                f"{path}: entries are pickled Python dicts (Contact-GraspNet's default); "
                "pass allow_pickle=True (CLI: --allow-pickle) if you trust the file"
            ) from exc
    groups = []
    for seg, T in poses.items():
        if segment is not None and seg != segment:
            continue
        T = T.reshape(-1, 4, 4)
        s = scores.get(seg)
        w = widths.get(seg, default_width_m)
        oid = int(seg) if isinstance(seg, (int, np.integer, float)) else -1
        groups.append(from_contact_graspnet_poses(T, None if s is None else s.reshape(-1), w,
                                                  gripper_depth_m=gripper_depth_m, object_ids=oid, frame=frame))
    if segment is not None and not groups:
        raise InputError(f"{path}: no segment {segment}; segments are {sorted(map(str, poses))}")
    arr = np.concatenate([g.array for g in groups], axis=0) if groups else np.zeros((0, GRASP_ARRAY_LEN))
    out = GraspGroup(arr, frame=frame)
    if len(out):
        out.scores = normalise_scores(out.scores)
    return out
