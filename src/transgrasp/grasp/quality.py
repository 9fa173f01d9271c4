"""Grasp score components as pure, vectorised functions over N candidates.

These are the terms of the paper's Sec. III-C (``S_radial``, ``S_angle``, ``S_centroid``,
``S_anti``, ``S_Q``). All inputs are in one frame (usually ``"cam"``), metres and radians.

Convention
----------
* ``axis`` is the object's unit principal axis ``v_main`` pointing up, ``axis_point`` a
  point on it (the geometric centroid).
* Contact normals are *outward* unit surface normals; contact 0 is touched by the pad on
  the −closing side, contact 1 by the +closing pad (see :mod:`transgrasp.grasp.contacts`).
* Wrenches are ``(f, τ/ρ)`` with τ about the centre of mass and ρ a characteristic
  length (``torque_length_m``), so forces and scaled torques share units (Newtons per
  unit normal force).

Soft-finger model for Q1 (why)
------------------------------
Two point contacts with Coulomb friction can never resist a torque about the line
through them, so their wrench hull is flat and Q1 would be 0 for every parallel-jaw
grasp. Rubber pads on glass make a contact patch that resists torsion. We use the
linearised soft-finger limit surface: per contact, ``n_edges`` friction-cone edges
(unit normal force, tangential ``μ``, no torsion) plus the pure normal force with
±``γ`` torsion, ``γ = (2/3) μ a`` for a uniform-pressure patch of radius ``a``. The
convex hull of these lies inside the true (elliptic) limit surface, so Q1 is
conservative. Dex-Net adds pure torsion points instead; ours keep every generator a
physically reachable contact wrench.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from transgrasp.core.errors import InputError

__all__ = [
    "Q1_REASONS",
    "angle_score",
    "antipodal_score",
    "approach_angle",
    "centroid_offsets",
    "centroid_score",
    "ferrari_canny_q1",
    "line_in_friction_cones",
    "q1_reference",
    "q1_upper_bound",
    "radial_distance",
    "radial_score",
    "soft_finger_wrenches",
]

Q1_REASONS = ("ok", "no_contact", "outside_friction_cone", "origin_outside_hull", "degenerate_hull")
"""Why a Q1 value is what it is: 0 for every reason but ``"ok"``."""


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < 1e-12) or not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be finite non-zero vectors")
    return v / n


def radial_distance(centres: np.ndarray, axis_point: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(N,) distance ``d(c_g, v_main)`` of grasp centres (N, 3) from the axis line, metres."""
    a = _unit(axis, "axis")
    rel = np.asarray(centres, dtype=np.float64) - np.asarray(axis_point, dtype=np.float64)
    return np.linalg.norm(rel - np.outer(rel @ a, a), axis=1)


def radial_score(centres: np.ndarray, axis_point: np.ndarray, axis: np.ndarray, sigma_m: float) -> np.ndarray:
    """``S_radial = exp(−d(c_g, v_main)² / 2σ_r²)``, (N,) in (0, 1]."""
    d = radial_distance(centres, axis_point, axis)
    return np.exp(-(d**2) / (2 * sigma_m**2))


def approach_angle(approaches: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(N,) ``θ_app``: angle (rad, in [0, π]) between unit approaches (N, 3) and a reference direction.

    The reference is the object axis for side grasps (ideal ``θ = π/2``) or the table's up
    direction for top-down grasps (ideal ``θ = π``: approaching downward).
    """
    r = _unit(reference, "reference direction")
    a = _unit(approaches, "approach vectors")
    return np.arccos(np.clip(a @ r, -1.0, 1.0))


def angle_score(theta_app: np.ndarray, theta_ideal: float, sigma_rad: float) -> np.ndarray:
    """``S_angle = exp(−(θ_app − θ_ideal)² / 2σ_a²)``."""
    return np.exp(-((np.asarray(theta_app) - theta_ideal) ** 2) / (2 * sigma_rad**2))


def centroid_offsets(centres: np.ndarray, com: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Δ_axial (N,), Δ_lateral (N,))``: signed offset of centres from the CoM along the axis, distance across it."""
    a = _unit(axis, "axis")
    rel = np.asarray(centres, dtype=np.float64) - np.asarray(com, dtype=np.float64)
    axial = rel @ a
    lateral = np.linalg.norm(rel - np.outer(axial, a), axis=1)
    return axial, lateral


def centroid_score(axial_m: np.ndarray, lateral_m: np.ndarray, sigma_m: float) -> np.ndarray:
    """``S_centroid = exp(−(Δ_axial² + Δ_lateral²) / 2σ_c²)``."""
    return np.exp(-(np.asarray(axial_m) ** 2 + np.asarray(lateral_m) ** 2) / (2 * sigma_m**2))


def antipodal_score(contact_normals: np.ndarray, closing_axes: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """``S_anti`` (N,) in {0, 1} and the normal opposition angle ``θ_n`` (N,) radians.

    The paper's ``1(π − θ_n < 2β)``, ``β = atan μ``, compares the two normals only; it is
    necessary but not sufficient (two opposite normals at the ends of a tilted chord of a
    cylinder pass it while the pads slide). We also require each normal within ``β`` of
    the pad's push direction (the closing axis), the parallel-jaw antipodal condition of
    Dex-Net. Missing contacts (NaN) score 0.
    """
    n = np.asarray(contact_normals, dtype=np.float64)
    c = np.asarray(closing_axes, dtype=np.float64)
    beta = np.arctan(mu)
    cos_n = np.einsum("ni,ni->n", n[:, 0], n[:, 1])
    theta_n = np.arccos(np.clip(cos_n, -1.0, 1.0))
    push_ok = (np.einsum("ni,ni->n", n[:, 0], -c) >= np.cos(beta)) & (np.einsum("ni,ni->n", n[:, 1], c) >= np.cos(beta))
    ok = (np.pi - theta_n < 2 * beta) & push_ok
    ok &= np.all(np.isfinite(n), axis=(1, 2))
    return ok.astype(np.float64), np.where(np.isfinite(theta_n), theta_n, np.nan)


def line_in_friction_cones(contacts: np.ndarray, contact_normals: np.ndarray, mu: float) -> np.ndarray:
    """(N,) bool: the line between the two contacts lies inside both (circular) friction cones.

    Nguyen's condition: necessary for force closure with two contacts, soft or hard. Our
    polyhedral cones are inscribed in the circular ones, so where it fails Q1 is exactly 0
    and no hull needs computing.
    """
    p = np.asarray(contacts, dtype=np.float64)
    n = np.asarray(contact_normals, dtype=np.float64)
    line = p[:, 1] - p[:, 0]
    length = np.linalg.norm(line, axis=1)
    ok = np.isfinite(length) & (length > 1e-9)
    u = line / np.where(ok, length, 1.0)[:, None]
    cos_b = np.cos(np.arctan(mu))
    # pad 0 pushes the object along +u (its inward normal -n0 should align with u), pad 1 along -u
    ok &= (np.einsum("ni,ni->n", -n[:, 0], u) >= cos_b) & (np.einsum("ni,ni->n", -n[:, 1], -u) >= cos_b)
    return ok


def _tangent_frames(normals_in: np.ndarray, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t1 = hint - np.einsum("...i,...i->...", hint, normals_in)[..., None] * normals_in
    bad = np.linalg.norm(t1, axis=-1) < 1e-6
    if np.any(bad):
        alt = np.where(np.abs(normals_in[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        alt = alt - np.einsum("...i,...i->...", alt, normals_in)[..., None] * normals_in
        t1 = np.where(bad[..., None], alt, t1)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    t2 = np.cross(normals_in, t1)
    return t1, t2


def soft_finger_wrenches(
    contacts: np.ndarray,
    contact_normals: np.ndarray,
    com: np.ndarray,
    *,
    mu: float,
    n_edges: int = 8,
    torque_length_m: float,
    patch_radius_m: float,
    tangent_hint: np.ndarray,
) -> np.ndarray:
    """Contact wrench generators (N, 2·(n_edges + 2), 6) of two soft-finger contacts per grasp.

    Args:
        contacts, contact_normals: (N, 2, 3) positions (m) and outward unit normals.
        com: (3,) or (N, 3) the centre of mass torques are taken about.
        mu: friction coefficient; n_edges: cone discretisation.
        torque_length_m: ρ, torques are divided by it.
        patch_radius_m: soft-finger patch radius ``a`` (torsion ``γ = 2/3 μ a``).
        tangent_hint: (N, 3) a direction that fixes the cone edges' phase (the grasp height
            axis), so the polygon turns with the scene and Q1 is frame-invariant.
    """
    if n_edges < 3:
        raise InputError(f"n_edges must be >= 3 to span a friction cone, got {n_edges}")
    if not torque_length_m > 0:
        raise InputError(f"torque_length_m must be > 0, got {torque_length_m}")
    p = np.asarray(contacts, dtype=np.float64)
    n_in = -np.asarray(contact_normals, dtype=np.float64)
    hint = np.broadcast_to(np.asarray(tangent_hint, dtype=np.float64)[:, None, :], n_in.shape)
    t1, t2 = _tangent_frames(n_in, hint)
    phi = 2 * np.pi * np.arange(n_edges) / n_edges
    forces = n_in[:, :, None, :] + mu * (
        np.cos(phi)[None, None, :, None] * t1[:, :, None, :] + np.sin(phi)[None, None, :, None] * t2[:, :, None, :]
    )  # (N, 2, m, 3)
    r = p - np.broadcast_to(np.asarray(com, dtype=np.float64), (p.shape[0], 3))[:, None, :]
    torques = np.cross(r[:, :, None, :], forces) / torque_length_m
    gamma = (2.0 / 3.0) * mu * patch_radius_m / torque_length_m
    tau_n = np.cross(r, n_in) / torque_length_m  # (N, 2, 3)
    tors = np.stack([tau_n + gamma * n_in, tau_n - gamma * n_in], axis=2)  # (N, 2, 2, 3)
    normal_f = np.broadcast_to(n_in[:, :, None, :], tors.shape)
    w_edges = np.concatenate([forces, torques], axis=-1)
    w_tors = np.concatenate([normal_f, tors], axis=-1)
    return np.concatenate([w_edges, w_tors], axis=2).reshape(p.shape[0], -1, 6)


def _hull(points: np.ndarray) -> ConvexHull | None:
    """qhull without pre-merging (``Q0``: 3× faster on these 20-point 6-D sets, same facets to 1e-15), retried
    with scipy's default options on a precision error; None when neither builds a full-dimensional hull."""
    for options in ("Q0", None):
        try:
            return ConvexHull(points, qhull_options=options)
        except (QhullError, ValueError):
            continue
    return None


def ferrari_canny_q1(wrenches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ferrari–Canny Q1 per grasp from wrench generators (N, K, 6) with scipy qhull.

    Q1 is the radius of the largest origin-centred ball inside the convex hull: the
    smallest distance from the origin to a facet plane (qhull's ``equations`` are
    ``n·x + b ≤ 0`` inside with unit ``n``, so the distance is ``−b``).

    Returns:
        ``(q1 (N,) ≥ 0, reasons (N,) str)`` with reasons from :data:`Q1_REASONS`:
        ``"origin_outside_hull"`` (not force closure) or ``"degenerate_hull"`` (qhull
        could not build a full-dimensional hull, e.g. coplanar generators) give 0.
    """
    w = np.asarray(wrenches, dtype=np.float64)
    if w.ndim != 3 or w.shape[2] != 6:
        raise InputError(f"wrenches must be (N, K, 6), got {w.shape}")
    n = w.shape[0]
    q = np.zeros(n)
    reasons = np.full(n, "ok", dtype=object)
    for i in range(n):
        if not np.all(np.isfinite(w[i])):
            reasons[i] = "no_contact"
            continue
        hull = _hull(w[i])
        if hull is None:
            reasons[i] = "degenerate_hull"
            continue
        dist = -hull.equations[:, -1]
        if dist.min() <= 1e-12:
            reasons[i] = "origin_outside_hull"
            continue
        q[i] = float(dist.min())
    return q, reasons


def q1_upper_bound(wrenches: np.ndarray) -> np.ndarray:
    """(N,) cheap upper bound of Q1 from the same generators, without a hull.

    For a ball of radius r centred at the origin inside the hull, the hull's support
    function ``h(u) = max_k w_k · u`` is at least r in every unit direction u, so
    ``Q1 ≤ min_u h(u)``. We take u over the 12 signed coordinate axes of the wrench space
    and the 4 signed directions of the contact-line force and of the torsion about it.
    Used by the refiner to skip exact hulls that cannot change the top of the ranking.
    """
    w = np.asarray(wrenches, dtype=np.float64)
    n = w.shape[0]
    dirs = [np.broadcast_to(e, (n, 6)) for e in np.vstack([np.eye(6), -np.eye(6)])]
    line = w[:, 0, :3] - w[:, w.shape[1] // 2, :3]  # normal-force difference of the two contacts
    norm = np.linalg.norm(line, axis=1, keepdims=True)
    line = np.where(norm > 1e-12, line / np.maximum(norm, 1e-12), 0.0)
    zeros = np.zeros_like(line)
    for sign in (1.0, -1.0):
        dirs.append(np.concatenate([sign * line, zeros], axis=1))
        dirs.append(np.concatenate([zeros, sign * line], axis=1))
    support = np.stack([np.einsum("nki,ni->nk", w, u).max(axis=1) for u in dirs], axis=1)
    bound = support.min(axis=1)
    return np.where(np.all(np.isfinite(w), axis=(1, 2)), np.maximum(bound, 0.0), 0.0)


@functools.lru_cache(maxsize=64)
def q1_reference(*, mu: float, n_edges: int, torque_length_m: float, patch_radius_m: float) -> float:
    """Q1 of the ideal grasp used to normalise ``S_Q``: opposite contacts at ±ρ through the CoM."""
    rho = torque_length_m
    contacts = np.array([[[0.0, -rho, 0.0], [0.0, rho, 0.0]]])
    normals = np.array([[[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
    w = soft_finger_wrenches(
        contacts, normals, np.zeros(3), mu=mu, n_edges=n_edges, torque_length_m=rho,
        patch_radius_m=patch_radius_m, tangent_hint=np.array([[0.0, 0.0, 1.0]]),
    )
    q, _ = ferrari_canny_q1(w)
    return float(q[0])
