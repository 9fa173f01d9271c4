"""Where the two pads of a parallel-jaw grasp touch an object's cloud.

Convention
----------
Contact 0 is the pad on the ``−closing`` side, contact 1 the pad on the ``+closing``
side (gripper-local ``q_y < 0`` and ``q_y > 0``). Closing from outside inward, a pad
first touches the object's extreme point along its closing direction inside the pad's
footprint (``q_x ∈ [depth − finger_length, depth]``, ``|q_z| ≤ finger_width/2``). The
contact is the mean of the points within ``patch_tol_m`` of that extreme; its normal the mean
of their normals, each signed to face the pad: at an extreme point the outward surface normal
must face the finger, which resolves the sign ambiguity of camera-oriented normals at
silhouettes (where they are perpendicular to the view).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transgrasp.grasp.gripper import GripperConfig, grasp_local_points

__all__ = ["JawContacts", "jaw_contacts", "revolution_contact_cloud"]


@dataclass(frozen=True)
class JawContacts:
    """Contacts of N grasps (arrays in the grasps' frame, metres).

    Attributes:
        points: (N, 2, 3) contact positions (NaN where not found).
        normals: (N, 2, 3) unit outward surface normals at the contacts (facing their pad).
        valid: (N,) both pads touch the object.
        n_between: (N,) object points inside the closing region.
    """

    points: np.ndarray
    normals: np.ndarray
    valid: np.ndarray
    n_between: np.ndarray


def jaw_contacts(
    points: np.ndarray,
    normals: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths_m: np.ndarray,
    depths_m: np.ndarray,
    gripper: GripperConfig,
    *,
    patch_tol_m: float = 0.001,
    min_separation_m: float = 0.002,
) -> JawContacts:
    """Vectorised pad contacts of N grasps on one object's (P, 3) points and unit normals.

    Each pad's contact is the mean of the object points within ``patch_tol_m`` of the extreme along
    the pad's outward direction inside its footprint (a patch, stable under tiny perturbations); its
    normal is the mean of their normals, each signed to face that pad. ``valid`` is False
    when either footprint holds no object point or both pads would touch the same spot (contacts
    closer than ``min_separation_m`` along the closing axis).
    """
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    n = rotations.shape[0]
    out_p = np.full((n, 2, 3), np.nan)
    out_n = np.full((n, 2, 3), np.nan)
    valid = np.zeros(n, dtype=bool)
    n_between = np.zeros(n, dtype=np.int64)
    if n == 0 or len(pts) == 0:
        return JawContacts(out_p, out_n, valid, n_between)
    d = np.asarray(depths_m, dtype=np.float32)
    w = np.asarray(widths_m, dtype=np.float32)
    half_fw = np.float32(gripper.finger_width_m / 2)
    pts32, nrm32 = pts.astype(np.float32), nrm.astype(np.float32)
    best = np.full((n, 2), -np.inf, dtype=np.float32)
    for sl, q in grasp_local_points(pts32, rotations, translations, chunk=256):
        x, y = q[..., 0], q[..., 1]
        foot = (x <= d[sl, None]) & (x >= (d[sl] - gripper.finger_length_m)[:, None]) & (np.abs(q[..., 2]) <= half_fw)
        foot &= np.abs(y) < (w[sl] / 2)[:, None]
        n_between[sl] = foot.sum(axis=1)
        # (C, P) +1 where a normal faces the +closing pad; einsum and row-wise sums (not BLAS) keep every
        # candidate's result independent of which others share its chunk (fast == exhaustive, bit for bit)
        facing = np.sign(np.einsum("pi,ci->cp", nrm32, rotations[sl, :, 1].astype(np.float32)))
        facing[facing == 0] = 1.0
        for side, key, sign in ((0, -y, -1.0), (1, y, 1.0)):
            masked = np.where(foot, key, -np.inf)
            top = masked.max(axis=1)
            best[sl, side] = top
            patch = (masked >= (top - patch_tol_m)[:, None]).astype(np.float32)
            cnt = np.maximum(patch.sum(axis=1, keepdims=True), 1.0)
            pos = np.stack([(patch * pts32[:, k]).sum(axis=1) for k in range(3)], axis=1) / cnt
            signed = patch * (sign * facing)  # each normal turned toward this pad, then averaged
            nsum = np.stack([(signed * nrm32[:, k]).sum(axis=1) for k in range(3)], axis=1)
            norm = np.linalg.norm(nsum, axis=1, keepdims=True)
            ok = np.isfinite(top) & (norm[:, 0] > 1e-6)
            out_p[sl, side] = np.where(ok[:, None], pos, np.nan)
            out_n[sl, side] = np.where(ok[:, None], nsum / np.maximum(norm, 1e-12), np.nan)
    found = np.isfinite(out_p).all(axis=2)
    valid = found.all(axis=1) & ((best[:, 0] + best[:, 1]) > min_separation_m)
    return JawContacts(out_p, out_n, valid, n_between)


def revolution_contact_cloud(
    points: np.ndarray, centroid: np.ndarray, axis: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Visible points plus their 180° rotation about the axis, with radial (outward) normals.

    For a surface of revolution the outward wall normal at ``p`` is the direction from the axis to
    ``p``; rotating the visible half by π about the axis gives the half the camera cannot see.
    Points on the axis (|radial| < 1 mm: caps) keep the axis direction as their normal.
    Returns ``(points (2P, 3), normals (2P, 3))``.
    """
    v = axis / np.linalg.norm(axis)
    rel = points - centroid
    along = rel @ v
    radial = rel - np.outer(along, v)
    r = np.linalg.norm(radial, axis=1, keepdims=True)
    normals = np.where(r > 1e-3, radial / np.maximum(r, 1e-12), np.sign(along + 1e-12)[:, None] * v)
    back = centroid + np.outer(along, v) - radial
    back_n = 2 * np.outer(normals @ v, v) - normals  # rotation by π about v
    return np.concatenate([points, back]), np.concatenate([normals, back_n])
