"""Wall profiles of solids of revolution: outer polylines, exact-thickness offsets, r(z) and V(h).

A vessel is the revolution of a closed polygon in the meridional half-plane ``(r, z)``
about the z axis. Each kind builds its *outer* polyline from the axis at the outer
bottom ``(0, 0)`` up to the outer rim ``(r_rim, H)`` plus a wall thickness per
segment; the *inner* polyline is the exact offset of every outer segment by its
thickness toward the material side (the left of the direction of travel), so the
glass is exactly as thick as stated everywhere (flat walls, cones, arcs sampled as
chords). Vertex ``i`` of the inner polyline pairs with vertex ``i`` of the outer one,
which is what the collision pieces use.

Convention
----------
Object frame: origin at the centre of the outer bottom, +z up along the axis, metres.
Profiles are ``(N, 2)`` float64 arrays of ``(r, z)`` with non-decreasing z.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from transgrasp.core.errors import InputError

__all__ = [
    "KINDS",
    "KIND_DIMS",
    "build_outer_profile",
    "cavity_volume_below",
    "check_dims",
    "foot_of",
    "offset_profile",
    "radius_at",
    "spout_push",
    "spout_push_max",
]

# Dimension names each kind needs (metres); all must be positive.
KIND_DIMS: dict[str, tuple[str, ...]] = {
    "beaker": ("outer_diameter_m", "height_m", "wall_m", "base_m", "heel_radius_m", "rim_flare_m"),
    "graduated_cylinder": (
        "outer_diameter_m",
        "height_m",
        "wall_m",
        "inner_bottom_m",
        "foot_diameter_m",
        "foot_height_m",
    ),
    "test_tube": ("outer_diameter_m", "height_m", "wall_m"),
    "erlenmeyer": (
        "base_diameter_m",
        "height_m",
        "neck_outer_diameter_m",
        "neck_height_m",
        "wall_m",
        "base_m",
        "heel_radius_m",
    ),
    "reagent_bottle": (
        "body_diameter_m",
        "height_m",
        "shoulder_start_m",
        "neck_outer_diameter_m",
        "neck_height_m",
        "wall_m",
        "neck_wall_m",
        "base_m",
        "heel_radius_m",
    ),
    "volumetric_flask": (
        "bulb_diameter_m",
        "height_m",
        "flat_diameter_m",
        "neck_outer_diameter_m",
        "wall_m",
        "base_m",
    ),
}
KINDS: tuple[str, ...] = tuple(KIND_DIMS)
# Optional dimensions: fill_line_m (every kind: height of the nominal mark) and a beaker's pouring spout.
OPTIONAL_DIMS: dict[str, tuple[str, ...]] = {k: ("fill_line_m",) for k in KIND_DIMS}
OPTIONAL_DIMS["beaker"] = ("fill_line_m", "spout_m")
SPOUT_HALF_WIDTH_RAD = np.deg2rad(25.0)  # angular half-width of a beaker's pouring lip
SPOUT_LENGTH_FACTOR = 3.0  # the lip starts this many spout depths below the rim

_ARC_STEP_RAD = np.deg2rad(7.5)  # chord sampling of arcs: sagitta < 0.3 % of the arc radius


def _arc(center: tuple[float, float], radius: float, a0: float, a1: float) -> np.ndarray:
    """Points on an arc from angle ``a0`` to ``a1`` (radians, from +r toward +z), end points included."""
    n = max(2, int(np.ceil(abs(a1 - a0) / _ARC_STEP_RAD)) + 1)
    a = np.linspace(a0, a1, n)
    return np.stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)], axis=1)


def _segments_thickness(n_seg: int, values: list[tuple[int, float]]) -> np.ndarray:
    """Per-segment thickness from ``(first_segment_index, thickness)`` runs."""
    t = np.empty(n_seg)
    for k, (start, value) in enumerate(values):
        stop = values[k + 1][0] if k + 1 < len(values) else n_seg
        t[start:stop] = value
    return t


def _blend(t: np.ndarray, start: int, stop: int, t0: float, t1: float) -> None:
    """Linearly blend thickness from ``t0`` to ``t1`` over segments ``start..stop-1`` (in place)."""
    n = stop - start
    if n > 0:
        t[start:stop] = t0 + (t1 - t0) * (np.arange(n) + 0.5) / n


def _beaker(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    D, H, t, tb, rh, fl = (d[k] for k in KIND_DIMS["beaker"])
    R = D / 2.0
    _require(rh > t, "heel_radius_m must exceed wall_m")
    _require(R - rh > 0, "heel_radius_m must be smaller than the outer radius")
    flare_len = 3.0 * fl
    _require(H - flare_len - 0.5e-3 > rh + tb, "height_m too small for the heel and rim flare")
    heel = _arc((R - rh, rh), rh, -np.pi / 2, 0.0)
    z_flare = H - flare_len - 0.5e-3
    wall = [[R, z_flare]]
    if "spout_m" in d:
        # Break the wall where the lip starts (and in between) so collision bands follow the lip.
        z0 = H - SPOUT_LENGTH_FACTOR * d["spout_m"]
        _require(z0 > rh + tb, "spout_m too large for the beaker's height")
        if z0 < z_flare:
            wall = [[R, z0 + k * (z_flare - z0) / 4.0] for k in range(4)] + wall
    pts = np.vstack([[0.0, 0.0], heel, wall, [R + fl, H - 0.5e-3], [R + fl, H]])
    n_seg = len(pts) - 1
    th = np.full(n_seg, t)
    th[0] = tb
    _blend(th, 1, len(heel), tb, t)
    return pts, th


def _graduated_cylinder(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    D, H, t, zi, Df, hf = (d[k] for k in KIND_DIMS["graduated_cylinder"])
    R, Rf = D / 2.0, Df / 2.0
    _require(Rf > R, "foot_diameter_m must exceed outer_diameter_m")
    _require(zi > hf, "inner_bottom_m must lie above foot_height_m")
    _require(zi + 5e-3 < H, "height_m too small for the foot")
    # The tube's chain starts on the axis at the top of the foot; the foot disc (radius Rf,
    # height hf) is added by :func:`foot_of`. Tube bottom thickness = inner_bottom_m - foot_height_m.
    pts = np.array([[0.0, hf], [R, hf], [R, H]])
    th = np.array([zi - hf, t])
    return pts, th


def spout_push(dims: Mapping[str, float], theta_rad: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Outward radial displacement (m) of a beaker's pouring lip at angles/heights (broadcast).

    The lip points along +x of the object frame (theta = 0): ``D cos²(pi theta / (2 w)) ((z - z0)/(H - z0))²``
    for ``|theta| < w`` (w = 25°) and ``z > z0 = H - 3 D``; 0 elsewhere and for vessels without ``spout_m``.
    """
    theta = np.asarray(theta_rad, dtype=np.float64)
    z = np.asarray(z_m, dtype=np.float64)
    if "spout_m" not in dims:
        return np.zeros(np.broadcast(theta, z).shape)
    D, H = dims["spout_m"], dims["height_m"]
    z0 = H - SPOUT_LENGTH_FACTOR * D
    th = np.angle(np.exp(1j * theta))
    w = np.where(np.abs(th) < SPOUT_HALF_WIDTH_RAD, np.cos(np.pi * th / (2 * SPOUT_HALF_WIDTH_RAD)) ** 2, 0.0)
    s = np.clip((z - z0) / (H - z0), 0.0, None) ** 2
    return np.asarray(D * w * s)


def spout_push_max(dims: Mapping[str, float], theta_a: float, theta_b: float, z_m: np.ndarray) -> np.ndarray:
    """Largest :func:`spout_push` over the angular sector [theta_a, theta_b] at heights ``z_m``."""
    if "spout_m" not in dims:
        return np.zeros(np.shape(z_m))
    th = np.linspace(theta_a, theta_b, 33)
    return np.asarray(spout_push(dims, th[None, :], np.asarray(z_m)[:, None]).max(axis=1))


def foot_of(kind: str, dims: Mapping[str, float]) -> tuple[float, float] | None:
    """``(radius_m, height_m)`` of a solid foot disc under the wall chain, or None."""
    if kind == "graduated_cylinder":
        return dims["foot_diameter_m"] / 2.0, dims["foot_height_m"]
    return None


def _test_tube(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    D, H, t = (d[k] for k in KIND_DIMS["test_tube"])
    R = D / 2.0
    _require(H > R + 5e-3, "height_m must exceed the outer radius by at least 5 mm")
    pts = np.vstack([_arc((0.0, R), R, -np.pi / 2, 0.0), [R, H]])
    return pts, np.full(len(pts) - 1, t)


def _erlenmeyer(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    Db, H, Dn, hn, t, tb, rh = (d[k] for k in KIND_DIMS["erlenmeyer"])
    Rb, Rn = Db / 2.0, Dn / 2.0
    _require(Rb > Rn + rh, "base_diameter_m must exceed the neck diameter plus twice the heel radius")
    _require(rh > t, "heel_radius_m must exceed wall_m")
    z_neck = H - hn
    _require(z_neck > 2 * rh, "neck_height_m too large for height_m")
    c = (Rb - rh, rh)
    alpha = 0.0  # cone half-angle from vertical, solved so the cone is tangent to the heel arc
    for _ in range(50):
        e = (c[0] + rh * np.cos(alpha), c[1] + rh * np.sin(alpha))
        alpha = float(np.arctan2(e[0] - Rn, z_neck - e[1]))
    heel = _arc(c, rh, -np.pi / 2, alpha)
    pts = np.vstack([[0.0, 0.0], heel, [Rn, z_neck], [Rn, H]])
    th = np.full(len(pts) - 1, t)
    th[0] = tb
    _blend(th, 1, len(heel), tb, t)
    return pts, th


def _reagent_bottle(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    Db, H, zs, Dn, hn, t, tn, tb, rh = (d[k] for k in KIND_DIMS["reagent_bottle"])
    Rb, Rn = Db / 2.0, Dn / 2.0
    z_neck = H - hn
    _require(Rb > Rn + 1e-3, "body_diameter_m must exceed neck_outer_diameter_m by at least 2 mm")
    _require(rh > t, "heel_radius_m must exceed wall_m")
    _require(rh < zs < z_neck, "shoulder_start_m must lie between the heel and the neck")
    _require(Rn - tn > 0, "neck_wall_m must be smaller than the neck radius")
    heel = _arc((Rb - rh, rh), rh, -np.pi / 2, 0.0)
    # Shoulder: a rounded start (radius = 3 walls, a left turn must stay wider than the wall) then a
    # straight cone into the neck.
    rs = 3.0 * t
    cone = np.array([Rn - Rb + rs, z_neck - zs])  # approximate cone direction, refined below
    beta = float(np.arctan2(-cone[0], cone[1]))  # inward tilt of the cone from vertical
    for _ in range(50):
        e = (Rb - rs + rs * np.cos(beta), zs + rs * np.sin(beta))
        beta = float(np.arctan2(e[0] - Rn, z_neck - e[1]))
    shoulder = _arc((Rb - rs, zs), rs, 0.0, beta)
    shoulder = np.vstack([shoulder, [[Rn, z_neck]]])
    pts = np.vstack([[0.0, 0.0], heel, shoulder, [Rn, H]])
    n_seg = len(pts) - 1
    th = np.full(n_seg, t)
    th[0] = tb
    _blend(th, 1, len(heel), tb, t)
    th[-1] = tn  # the neck (thread) wall is thicker; the step sits in the convex neck corner
    return pts, th


def _volumetric_flask(d: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    Db, H, Df, Dn, t, tb = (d[k] for k in KIND_DIMS["volumetric_flask"])
    Rb, rf, Rn = Db / 2.0, Df / 2.0, Dn / 2.0
    _require(rf < Rb and Rn < Rb, "flat_diameter_m and neck_outer_diameter_m must be smaller than bulb_diameter_m")
    _require(Rn > t, "wall_m must be smaller than the neck radius")
    zc = float(np.sqrt(Rb**2 - rf**2))
    z_top = zc + float(np.sqrt(Rb**2 - Rn**2))
    _require(z_top + 10e-3 < H, "height_m leaves less than 10 mm of neck above the bulb")
    bulb = _arc((0.0, zc), Rb, float(np.arctan2(-zc, rf)), float(np.arccos(Rn / Rb)))
    pts = np.vstack([[0.0, 0.0], bulb, [Rn, H]])
    th = np.full(len(pts) - 1, t)
    th[0] = tb
    return pts, th


_BUILDERS = {
    "beaker": _beaker,
    "graduated_cylinder": _graduated_cylinder,
    "test_tube": _test_tube,
    "erlenmeyer": _erlenmeyer,
    "reagent_bottle": _reagent_bottle,
    "volumetric_flask": _volumetric_flask,
}


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise InputError(f"inconsistent vessel dimensions: {message}")


def check_dims(kind: str, dims: Mapping[str, float]) -> dict[str, float]:
    """Validate a kind's dimension mapping; return it as plain floats.

    Raises:
        InputError: unknown kind, missing or unknown keys, non-finite or non-positive values.
    """
    if kind not in KIND_DIMS:
        raise InputError(f"unknown vessel kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    need = KIND_DIMS[kind]
    missing = [k for k in need if k not in dims]
    extra = [k for k in dims if k not in need and k not in OPTIONAL_DIMS[kind]]
    if missing or extra:
        raise InputError(
            f"{kind} dimensions: missing {missing or 'none'}, unknown {extra or 'none'}; "
            f"expected {', '.join(need)} (metres) and optionally {', '.join(OPTIONAL_DIMS[kind])}"
        )
    out: dict[str, float] = {}
    for k, v in dims.items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise InputError(f"{kind} dimension {k} must be a number in metres, got {v!r}") from None
        if not np.isfinite(fv) or fv <= 0.0:
            raise InputError(f"{kind} dimension {k} must be a positive length in metres, got {v!r}")
        if fv > 2.0:
            raise InputError(f"{kind} dimension {k} = {fv} is over 2 m; dimensions are metres (divide mm by 1000)")
        out[k] = fv
    return out


def build_outer_profile(kind: str, dims: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Outer polyline and per-segment wall thickness of a vessel kind.

    Args:
        kind: one of :data:`KINDS`.
        dims: the kind's dimensions (:data:`KIND_DIMS`), metres.

    Returns:
        ``outer`` (N, 2) ``(r, z)`` from the axis at the outer bottom (``(0, 0)``, or the top of
        the foot, see :func:`foot_of`) to the outer rim, and ``thickness`` (N-1,)
        metres, the glass thickness across each segment.
    """
    d = check_dims(kind, dims)
    pts, th = _BUILDERS[kind](d)
    pts = np.asarray(pts, dtype=np.float64)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    return pts[keep], th[keep[1:]]


def offset_profile(outer: np.ndarray, thickness: np.ndarray) -> np.ndarray:
    """Inner polyline: every outer segment moved by its thickness to its left (the material side).

    Vertex ``i`` is the intersection of the offset lines of segments ``i-1`` and ``i``
    (the end vertices use their only segment), so each inner segment is parallel to its
    outer segment at exactly that segment's thickness.

    Args:
        outer: (N, 2) ``(r, z)`` polyline, travelling with the glass on its left.
        thickness: (N-1,) metres.

    Returns:
        (N, 2) inner polyline.

    Raises:
        InputError: the offset folds over itself (a wall thicker than a curvature radius allows).
    """
    seg = np.diff(outer, axis=0)
    length = np.linalg.norm(seg, axis=1)
    tang = seg / length[:, None]
    normal = np.stack([-tang[:, 1], tang[:, 0]], axis=1)  # left normal
    p0 = outer[:-1] + normal * thickness[:, None]
    inner = np.empty_like(outer)
    inner[0] = p0[0]
    inner[-1] = outer[-1] + normal[-1] * thickness[-1]
    for i in range(1, len(outer) - 1):
        a, b = i - 1, i
        cross = tang[a, 0] * tang[b, 1] - tang[a, 1] * tang[b, 0]
        if abs(cross) < 1e-9:
            inner[i] = outer[i] + 0.5 * (normal[a] * thickness[a] + normal[b] * thickness[b])
            continue
        # p0[a] + s * tang[a] = p0[b] + u * tang[b]
        diff = p0[b] - p0[a]
        s = (diff[0] * tang[b, 1] - diff[1] * tang[b, 0]) / cross
        inner[i] = p0[a] + s * tang[a]
    inner[0, 0] = 0.0  # the inner bottom starts on the axis
    seg_in = np.diff(inner, axis=0)
    if np.any(np.einsum("ij,ij->i", seg_in, seg) < -1e-12) or np.any(np.diff(inner[:, 1]) < -1e-9):
        raise InputError(
            "inconsistent vessel dimensions: the wall is too thick for the profile's curvature "
            "(the inner surface folds over); reduce wall_m/base_m or enlarge the radii"
        )
    if np.any(inner[1:, 0] <= 0.0):
        raise InputError("inconsistent vessel dimensions: the wall thickness closes the cavity")
    return inner


def radius_at(profile: np.ndarray, z: np.ndarray | float) -> np.ndarray:
    """Largest radius of a z-monotonic polyline at heights ``z`` (0 outside its z range).

    Args:
        profile: (N, 2) ``(r, z)`` with non-decreasing z.
        z: heights, metres, any shape.

    Returns:
        radii, metres, shape of ``z``.
    """
    zq = np.asarray(z, dtype=np.float64)
    flat = zq.reshape(-1)
    r0, z0 = profile[:-1, 0], profile[:-1, 1]
    r1, z1 = profile[1:, 0], profile[1:, 1]
    dz = z1 - z0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (flat[:, None] - z0[None, :]) / np.where(dz > 0, dz, np.inf)[None, :]
    inside = (flat[:, None] >= z0[None, :]) & (flat[:, None] <= z1[None, :])
    r_seg = np.where(dz[None, :] > 0, r0 + np.clip(u, 0.0, 1.0) * (r1 - r0), np.maximum(r0, r1)[None, :])
    r = np.where(inside, r_seg, 0.0).max(axis=1, initial=0.0)
    return r.reshape(zq.shape)


def cavity_volume_below(inner: np.ndarray, h: np.ndarray | float) -> np.ndarray:
    """Exact volume (m³) of the revolved inner polyline between its bottom and height ``h``.

    Sums frusta ``π/3 Δz (r_a² + r_a r_b + r_b²)`` of the segments clipped to ``z ≤ h``.
    """
    hq = np.asarray(h, dtype=np.float64)
    flat = hq.reshape(-1)
    r0, z0 = inner[:-1, 0], inner[:-1, 1]
    r1, z1 = inner[1:, 0], inner[1:, 1]
    dz = z1 - z0
    top = np.clip(flat[:, None], z0[None, :], z1[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(dz[None, :] > 0, (top - z0[None, :]) / np.where(dz > 0, dz, 1.0)[None, :], 0.0)
    rb = r0 + u * (r1 - r0)
    vol = np.pi / 3.0 * (top - z0[None, :]) * (r0**2 + r0 * rb + rb**2)
    return vol.sum(axis=1).reshape(hq.shape)
