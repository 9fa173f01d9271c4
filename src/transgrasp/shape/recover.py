"""Recovery: vessels the detector missed, proposed from the sensor's own tell and judged by their object models.

A RealSense-like sensor loses or sees through most of a glass vessel's pixels, but what it does return of it (the
opaque foot, a cap, the front wall's glints) lies *above* the bench plane, where the bench itself would be. So a
vessel standing on the bench leaves a compact region of returns above the plane, with holes, inside the bench — a
region the detector's masks may not cover. :func:`propose_from_depth` turns each such region into a candidate
mask (the convex hull of its above-plane returns: a solid of revolution's silhouette is close to convex, and the
hull also takes in the missing pixels between the returns); the consistency stage then models and verifies it
like any detection, and :func:`glass_evidence` asks whether the sensor saw it as glass (missing or seen-through
returns across its model's silhouette) rather than as an opaque object, which the detector is right to ignore.

Sizes are metres, converted to pixels at each region's own depth; numpy/scipy (qhull for the hulls), OpenCV for
the full-frame binary morphology (exactly ndimage's max/min filters on a binary image, 10-30x faster).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.shape.model import RevolutionModel
from transgrasp.shape.verify import VerifyConfig, catalogue_ranges

__all__ = ["GlassEvidence", "Proposal", "bench_noise", "glass_evidence", "height_above_plane", "propose_from_depth"]

_CHUNK = 1 << 16
"""Elements a step of the full-frame passes works on. A full-frame temporary costs more than its arithmetic when
the allocator hands it fresh pages (1280x720 float64 is 7 MB: the height map took 9 ms so, 2 ms reusing memory);
in chunks this size the temporaries stay small and are reused."""


def _row_blocks(H: int, W: int) -> list[slice]:
    step = max(1, _CHUNK // max(W, 1))
    return [slice(r, min(r + step, H)) for r in range(0, H, step)]


@dataclass(frozen=True)
class Proposal:
    """A candidate vessel from the depth alone.

    Attributes:
        mask: (H, W) bool, the convex hull of the region's above-plane returns, less what other detections cover.
        n_above: above-plane returns in the region.
        missing_share: share of the hull's pixels without a return.
        depth_m: median depth of the region's returns (the scale its sizes were judged at).
    """

    mask: np.ndarray
    n_above: int
    missing_share: float
    depth_m: float
    noise_a: float = 0.0
    """The frame's bench noise ``a`` (:func:`bench_noise`): returns within ``max(recover_min_height_m,
    recover_noise_k a z)`` of the plane are the bench."""


def height_above_plane(
    depth_m: np.ndarray, intrinsics: CameraIntrinsics, plane_normal: np.ndarray, plane_offset_m: float
) -> np.ndarray:
    """(H, W) float32 metres above the plane ``normal . p + offset = 0`` (normal toward the camera); NaN where
    the depth is missing."""
    H, W = depth_m.shape
    n = np.asarray(plane_normal, np.float64)
    n = n / np.linalg.norm(n)
    # n . (z * ray) + offset with ray = ((u - cx) / fx, (v - cy) / fy, 1): separable in u and v
    cu = (np.arange(W) - intrinsics.cx) / intrinsics.fx * n[0]
    cv = (np.arange(H) - intrinsics.cy) / intrinsics.fy * n[1]
    h = np.empty((H, W), np.result_type(depth_m.dtype, np.float32))
    for rows in _row_blocks(H, W):
        # ``depth * float32(cv + cu + n_z) + offset``, a block of rows at a time (see _CHUNK)
        per_metre = cv[rows, None] + cu[None, :]
        per_metre += n[2]
        out = h[rows]
        np.multiply(depth_m[rows], per_metre.astype(np.float32), out=out)
        out += np.float32(plane_offset_m)
        np.copyto(out, np.float32(np.nan), where=~(depth_m[rows] > 0))
    return h.astype(np.float32, copy=False)


def bench_noise(depth_m: np.ndarray, height_m: np.ndarray, band_m: float = 0.03) -> float:
    """The bench's height noise as ``sigma_h(z) = a z``: ``a`` (dimensionless), a robust (MAD) fit over the returns
    within ``band_m`` of the plane; 0 when there are too few.

    Why linear: a stereo sensor's depth error grows as ``z**2``, and a depth error moves a bench point off the
    plane by that error times ``|n . ray|``, which on the plane is ``offset / z``. Estimated on each frame, so a
    noisier sensor or a farther bench raises the cut by itself (Tracebot D435 frames: a = 0.004, i.e. 2 mm of
    height noise at 0.5 m).
    """
    d, hh = np.ravel(depth_m), np.ravel(height_m)
    near = np.empty(d.shape, bool)
    chunks = [slice(i, min(i + _CHUNK, len(d))) for i in range(0, len(d), _CHUNK)]
    with np.errstate(invalid="ignore"):
        for c in chunks:
            np.less(np.abs(hh[c]), band_m, out=near[c])  # False where NaN or infinite
            near[c] &= d[c] > 0
    count = int(np.count_nonzero(near))
    if count < 100:
        return 0.0
    # every step-th near return in raster order, picked chunk by chunk (see _CHUNK)
    step, seen, picked = max(1, count // 50000), 0, []
    for c in chunks:
        local = np.flatnonzero(near[c])
        picked.append(local[(-seen) % step:: step] + c.start)
        seen += len(local)
    idx = np.concatenate(picked)
    z = d[idx].astype(np.float64)
    r = hh[idx].astype(np.float64)
    return float(1.4826 * np.median(np.abs(r - np.median(r)) / z))


def bench_missing_share(
    depth_m: np.ndarray, intrinsics: CameraIntrinsics, plane: tuple[np.ndarray, float], at_depth_m: float,
    exclude: np.ndarray | None, cfg: VerifyConfig, band_m: float = 0.1,
) -> float:
    """How often the sensor loses a return on the bench at about ``at_depth_m``: the share of pixels without one
    among those whose rays meet the bench plane within ``band_m`` of that depth, outside ``exclude`` (objects)
    grown by ``recover_gap_m``. The bench's speckle grows with distance; a region is glass only when it loses
    clearly more than that."""
    H, W = depth_m.shape
    step = max(1, int(np.sqrt(H * W / 60000)))  # a regular subsample: ~60k pixels are plenty for a share
    vv, uu = np.mgrid[0:H:step, 0:W:step]
    vv, uu = vv.ravel(), uu.ravel()
    n = np.asarray(plane[0], np.float64)
    n = n / np.linalg.norm(n)
    down = (uu - intrinsics.cx) / intrinsics.fx * n[0] + (vv - intrinsics.cy) / intrinsics.fy * n[1] + n[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down < -1e-9, -plane[1] / down, np.inf)
    sel = np.abs(t - at_depth_m) <= band_m
    if exclude is not None and exclude.any():
        k = max(1, int(np.ceil(cfg.recover_gap_m * intrinsics.fx / max(at_depth_m, 0.1))))
        # grown on exclude's box only, by cv2.dilate (as ndimage's maximum filter: what lies outside the image
        # does not count; a full-frame filter at 1280x720 costs ~4 ms)
        rows, cols = np.flatnonzero(exclude.any(axis=1)), np.flatnonzero(exclude.any(axis=0))
        v0, v1 = max(int(rows[0]) - k, 0), min(int(rows[-1]) + k + 1, H)
        u0, u1 = max(int(cols[0]) - k, 0), min(int(cols[-1]) + k + 1, W)
        grown = cv2.dilate(exclude[v0:v1, u0:u1].astype(np.uint8), np.ones((2 * k + 1, 2 * k + 1), np.uint8))
        inside = (vv >= v0) & (vv < v1) & (uu >= u0) & (uu < u1)  # the samples it can reach
        sel[inside] &= grown[vv[inside] - v0, uu[inside] - u0] == 0
    d = depth_m[vv[sel], uu[sel]]
    # a return far off the plane there is something else standing on the bench, not the bench
    on = (d <= 0) | (np.abs(d - t[sel]) <= max(cfg.bench_tol_m, 0.0))
    if on.sum() < 50:
        return 0.0
    return float((d[on] <= 0).mean())


def _footprint_pixels(
    vv: np.ndarray, uu: np.ndarray, depth: np.ndarray, h: np.ndarray, intrinsics: CameraIntrinsics,
    plane_normal: np.ndarray, shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Where the returns' points, dropped straight down onto the bench, are seen: the object stands there, so its
    silhouette reaches down to them — the lowest ``recover_min_height_m`` of it returns like the bench does and
    is not in the region, and without it the foot (which fixes the object's distance) would be placed too far."""
    n = np.asarray(plane_normal, np.float64)
    n = n / np.linalg.norm(n)
    z = depth[vv, uu].astype(np.float64)
    p = np.column_stack([(uu - intrinsics.cx) / intrinsics.fx * z, (vv - intrinsics.cy) / intrinsics.fy * z, z])
    g = p - np.outer(h[vv, uu].astype(np.float64), n)
    ok = g[:, 2] > 1e-3
    g = g[ok]
    fu = np.rint(intrinsics.fx * g[:, 0] / g[:, 2] + intrinsics.cx).astype(np.int64)
    fv = np.rint(intrinsics.fy * g[:, 1] / g[:, 2] + intrinsics.cy).astype(np.int64)
    inside = (fu >= 0) & (fu < shape[1]) & (fv >= 0) & (fv < shape[0])
    return fv[inside], fu[inside]


def _hull_mask(vv: np.ndarray, uu: np.ndarray, shape: tuple[int, int]) -> np.ndarray | None:
    """The filled convex hull of pixels (qhull for the hull), or None when they are (nearly) collinear."""
    box = _hull_box(vv, uu)
    if box is None:
        return None
    v0, u0, inside = box
    out = np.zeros(shape, bool)
    out[v0:v0 + inside.shape[0], u0:u0 + inside.shape[1]] = inside
    return out


def _hull_box(vv: np.ndarray, uu: np.ndarray) -> tuple[int, int, np.ndarray] | None:
    """:func:`_hull_mask` on the pixels' bounding box: ``(v0, u0, inside)``, or None when they are collinear.

    Filled row by row: each row's span between the hull's left and right edges (a convex polygon meets a row in
    one interval), so the cost is rows x edges rather than pixels x facets."""
    v0, v1 = int(vv.min()), int(vv.max()) + 1
    u0, u1 = int(uu.min()), int(uu.max()) + 1
    if len(vv) > 4 * (v1 - v0):
        # many pixels a row: each row's leftmost and rightmost have the same hull (every other pixel of the row
        # lies between them), and qhull's cost grows with the points (a large region: 20 ms -> 1 ms)
        occ = np.zeros((v1 - v0, u1 - u0), bool)
        occ[vv - v0, uu - u0] = True
        filled = np.flatnonzero(occ.any(axis=1))
        first = occ[filled].argmax(axis=1)
        last = occ.shape[1] - 1 - occ[filled, ::-1].argmax(axis=1)
        vv, uu = np.concatenate([filled, filled]) + v0, np.concatenate([first, last]) + u0
    pts = np.column_stack([uu, vv]).astype(np.float64)
    try:
        hull = ConvexHull(pts)
    except QhullError:
        return None
    poly = pts[hull.vertices]
    a, b = poly, np.roll(poly, -1, axis=0)
    rows = np.arange(v0, v1, dtype=np.float64)
    lo_v, hi_v = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    dv = b[:, 1] - a[:, 1]
    flat = np.abs(dv) < 1e-12
    # u where each edge crosses each row (rows x edges); edges not spanning the row are left out
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rows[:, None] - a[None, :, 1]) / np.where(flat, 1.0, dv)[None, :]
    u_cross = a[None, :, 0] + t * (b[:, 0] - a[:, 0])[None, :]
    spans = (rows[:, None] >= lo_v[None, :] - 1e-9) & (rows[:, None] <= hi_v[None, :] + 1e-9) & ~flat[None, :]
    left = np.where(spans, u_cross, np.inf).min(axis=1)
    right = np.where(spans, u_cross, -np.inf).max(axis=1)
    # horizontal edges lying on a row widen it to their ends
    for k in np.flatnonzero(flat):
        r = int(np.rint(a[k, 1])) - v0
        if 0 <= r < len(rows):
            left[r] = min(left[r], a[k, 0], b[k, 0])
            right[r] = max(right[r], a[k, 0], b[k, 0])
    cols = np.arange(u0, u1, dtype=np.float64)
    # half a pixel of slack so the hull's own vertices are in
    inside = (cols[None, :] >= left[:, None] - 0.5) & (cols[None, :] <= right[:, None] + 0.5)
    return v0, u0, inside


def _close_and_label(above: np.ndarray, k: int) -> tuple[np.ndarray, int]:
    """``above`` closed by a ``k`` x ``k`` square, then its 4-connected regions: ``(labels, n)``, the regions of
    ``ndimage.label`` (their numbering may differ: :func:`propose_from_depth` does not depend on it).

    The closing is a maximum then a minimum over the same window, both ignoring what lies outside the image
    (``ndimage.minimum_filter(ndimage.maximum_filter(above, k), k)``, pixel for pixel); OpenCV's filters on
    uint8 take ~0.5 ms at 1280x720 against ndimage's ~10 ms, its labelling about half ndimage's."""
    a8 = np.ascontiguousarray(above, dtype=bool).view(np.uint8)
    closed = cv2.morphologyEx(a8, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    n, labels = cv2.connectedComponents(closed, connectivity=4, ltype=cv2.CV_32S)
    return labels, int(n) - 1


def propose_from_depth(
    depth_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane_normal: np.ndarray,
    plane_offset_m: float,
    covered: np.ndarray | None,
    cfg: VerifyConfig,
) -> list[Proposal]:
    """Candidate masks where the raw depth shows an object on the bench that no detection covers.

    1. Returns above the plane by more than ``recover_min_height_m`` and ``recover_noise_k`` times the bench's own
       noise at their depth (:func:`bench_noise`), and less than the tallest catalogue vessel (with the size
       margin), not within ``recover_gap_m`` of a pixel ``covered`` (what the kept detections hold).
    2. Regions: those returns closed over gaps of ``recover_gap_m`` (the holes a glass wall leaves between its
       returns), at the frame's typical depth of such returns, then labelled.
    3. A region whose returns span less than the smallest catalogue vessel (width and height at its depth, with
       the size margin) is sensor noise, one 1.5 times wider than the pre-check's largest is the room; the others
       become the convex hull of their returns and of where those
       returns, dropped onto the bench, are seen (the object stands there: its lowest centimetre returns like
       the bench and would be missing), largest first, at most ``recover_max``.
    """
    depth = np.asarray(depth_m, np.float32)
    H, W = depth.shape
    h = height_above_plane(depth, intrinsics, plane_normal, plane_offset_m)
    r_lo, r_hi, h_lo, h_hi = catalogue_ranges()
    noise = bench_noise(depth, h)
    above = np.empty((H, W), bool)
    h_max = h_hi * (1 + cfg.size_margin)
    for rows in _row_blocks(H, W):
        floor = np.maximum(np.float32(cfg.recover_min_height_m),
                           np.float32(cfg.recover_noise_k * noise) * depth[rows])
        with np.errstate(invalid="ignore"):
            np.greater(h[rows], floor, out=above[rows])
            above[rows] &= h[rows] < h_max
    if covered is not None and covered.any():
        c_rows, c_cols = np.flatnonzero(covered.any(axis=1)), np.flatnonzero(covered.any(axis=0))
        c_box = np.s_[c_rows[0]:c_rows[-1] + 1, c_cols[0]:c_cols[-1] + 1]
        seen = covered[c_box] & (depth[c_box] > 0)
        z_cov = float(np.median(depth[c_box][seen])) if seen.any() else 1.0
        k = max(1, int(np.ceil(cfg.recover_gap_m * intrinsics.fx / max(z_cov, 0.1))))
        # dilated on the detections' bounding box only (a full-frame filter at 1280x720 costs ~10 ms)
        v0, v1 = max(c_rows[0] - k, 0), min(c_rows[-1] + k + 1, H)
        u0, u1 = max(c_cols[0] - k, 0), min(c_cols[-1] + k + 1, W)
        # cv2.dilate ignores what lies outside the image, as a maximum filter padded with zeros does
        grown = cv2.dilate(covered[v0:v1, u0:u1].astype(np.uint8), np.ones((2 * k + 1, 2 * k + 1), np.uint8))
        above[v0:v1, u0:u1] &= grown == 0
    if not above.any():
        return []
    z_typ = float(np.median(depth[above]))
    k = max(1, int(np.ceil(cfg.recover_gap_m * intrinsics.fx / max(z_typ, 0.1))))
    labels, n = _close_and_label(above, k)
    if n == 0:
        return []
    shrink = 1 - cfg.size_margin
    # wider than any vessel standing or lying by half again the pre-check's own limit (which would drop it after
    # the hull's cost): the room behind the bench, a wall
    grow = (1 + cfg.size_margin) * cfg.precheck_slack
    too_wide_m = 1.5 * max(2 * r_hi * grow, h_hi * grow)
    props: list[tuple[int, tuple[int, int], Proposal]] = []
    for idx, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        region = labels[sl] == idx
        sub = region & above[sl]
        vv, uu = np.nonzero(sub)
        if len(vv) < 10:
            continue
        z = float(np.median(depth[sl][sub]))
        px_per_m = intrinsics.fx / max(z, 0.1)
        width_px = uu.max() - uu.min() + 1
        too_narrow = width_px < 2 * r_lo * shrink * px_per_m
        if too_narrow or (vv.max() - vv.min() + 1) < h_lo * shrink * px_per_m or width_px > too_wide_m * px_per_m:
            continue
        vv, uu = vv + sl[0].start, uu + sl[1].start
        fv, fu = _footprint_pixels(vv, uu, depth, h, intrinsics, plane_normal, (H, W))
        box = _hull_box(np.concatenate([vv, fv]), np.concatenate([uu, fu]))
        if box is None:
            continue
        # everything per hull on its bounding box (full-frame masks cost ~0.3 ms an operation at 1280x720)
        hv0, hu0, inside = box
        win = np.s_[hv0:hv0 + inside.shape[0], hu0:hu0 + inside.shape[1]]
        if covered is not None:
            inside &= ~covered[win]
        n_px = int(inside.sum())
        if n_px == 0:
            continue
        missing = float((depth[win][inside] <= 0).mean())
        hull = np.zeros((H, W), bool)
        hull[win] = inside
        first = divmod(int(np.argmax(region)), region.shape[1])  # the region's first pixel in raster order
        props.append((n_px, (first[0] + sl[0].start, first[1] + sl[1].start), Proposal(hull, len(vv), missing, z,
                                                                                       noise)))
    # largest first; equal sizes in the order of the regions' first pixels
    props.sort(key=lambda p: (-p[0], p[1]))
    return [p[2] for p in props[: cfg.recover_max]]


@dataclass(frozen=True)
class GlassEvidence:
    """How the sensor saw a model's silhouette: ``n`` pixels, ``missing`` share without a return, ``behind``
    share whose return lies more than ``recover_see_through_m`` beyond the model's back and on the bench (seen
    *through* it to the bench behind: no opaque object returns from there; an open cup's inside returns between
    its front and back; with no plane given, any return beyond the back counts), and
    ``bench_missing``: the share of the bench around it without a return."""

    n: int
    missing: float
    behind: float
    bench_missing: float = 0.0

    @property
    def excess_missing(self) -> float:
        """The share of the silhouette without a return beyond what the bench at that depth loses anyway."""
        return self.missing - self.bench_missing

    def is_glass(self, cfg: VerifyConfig) -> bool:
        """Whether the sensor saw the silhouette as glass: it lost clearly more returns there than on the bench
        at that depth (``recover_min_glass_share``; the D435's and the Kinect's tell); with
        ``recover_see_through`` also when most returns there are the bench seen through it (a D415's)."""
        if self.excess_missing >= cfg.recover_min_glass_share:
            return True
        return cfg.recover_see_through and self.behind >= cfg.recover_min_see_through


def glass_evidence(
    model: RevolutionModel, depth_m: np.ndarray, intrinsics: CameraIntrinsics, cfg: VerifyConfig,
    mask: np.ndarray | None = None, occupied: np.ndarray | None = None,
    plane: tuple[np.ndarray, float] | None = None, noise_a: float = 0.0,
) -> GlassEvidence:
    """The sensor's view of ``model`` inside its rendered silhouette (and ``mask``, when given), and how often the
    bench at its depth loses a return (:func:`bench_missing_share`, less ``occupied``: other objects); a return
    counts as the bench when it lies within the proposals' cut of the plane (``noise_a``: the frame's
    :func:`bench_noise`)."""
    box = model.project_bbox(intrinsics)
    if mask is not None and box is not None:
        # only the silhouette inside the mask counts: cast the rays of the mask's box alone (a misplaced proposal's
        # model can span the whole frame, or reach behind the camera: 1 s a render at 640x480)
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        if len(rows) == 0:
            return GlassEvidence(0, 0.0, 0.0, 0.0)
        x0, y0 = max(box[0], int(cols[0])), max(box[1], int(rows[0]))
        x1, y1 = min(box[2], int(cols[-1]) + 1), min(box[3], int(rows[-1]) + 1)
        box = (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None
    if box is None:
        return GlassEvidence(0, 0.0, 0.0, 0.0)
    x0, y0, x1, y1 = box
    # one cast of the rays of the box's pixels (of the mask's alone, when given) gives both the model's front, as
    # ``model.render`` draws it, and where each ray leaves the solid: a render and a second cast cost ~3x
    cast = mask[y0:y1, x0:x1] if mask is not None else np.ones((y1 - y0, x1 - x0), bool)
    cv_, cu_ = np.nonzero(cast)
    rays = np.column_stack([(cu_ + x0 - intrinsics.cx) / intrinsics.fx, (cv_ + y0 - intrinsics.cy) / intrinsics.fy,
                            np.ones(len(cu_))])
    # a ray's hits do not depend on the others cast with it; in chunks, the solver's (rays x frusta) temporaries
    # stay small and each chunk spans only its own rays' band of frusta (~2x faster at 15k rays)
    front, back = np.empty(len(rays)), np.empty(len(rays))
    for i in range(0, len(rays), 4096):
        seg_t, t_bottom, t_top = model.segment_hits(rays[i:i + 4096])
        # the nearest hit (RevolutionModel.intersect: an open top has no top disk) ...
        near = np.minimum(t_bottom, np.full_like(t_top, np.inf) if model.open_top else t_top)
        # ... and where the ray leaves the solid: its farthest hit of any piece (-inf: none)
        far = np.maximum(np.where(np.isfinite(t_bottom), t_bottom, -np.inf),
                         np.where(np.isfinite(t_top), t_top, -np.inf))
        if seg_t.shape[1]:
            near = np.minimum(near, seg_t.min(axis=1))
            far = np.maximum(far, np.where(np.isfinite(seg_t), seg_t, -np.inf).max(axis=1))
        front[i:i + 4096], back[i:i + 4096] = near, far
    z_cast = np.where(np.isfinite(front), front, 0.0).astype(np.float32)  # the model's depth, as rendered
    at = np.full(cast.shape, -1, np.int64)  # which cast ray each pixel of the box is
    at[cv_, cu_] = np.arange(len(cu_))
    sil = np.zeros(cast.shape, bool)  # the silhouette (inside the mask) on the box: nothing of it lies outside
    sil[cv_, cu_] = z_cast > 0
    if not sil.any():
        return GlassEvidence(0, 0.0, 0.0, 0.0)
    # judged inside: the outermost ``recover_inset_m`` of a silhouette is where a model a pixel too wide sees the
    # bench past an opaque object (a thin pipette is mostly border)
    inset = int(np.ceil(cfg.recover_inset_m * intrinsics.fx / max(float(np.median(z_cast[at[sil]])), 0.1)))
    if inset > 0:
        # on the box, as on the whole frame: outside it the silhouette is empty, as the erosion's border is
        inner = ndimage.binary_erosion(sil, iterations=inset)
        if inner.sum() >= 20:
            sil = inner
    n = int(sil.sum())
    sv, su = np.nonzero(sil)
    j = at[sv, su]
    vv, uu = sv + y0, su + x0
    raw = depth_m[vv, uu]
    missing = raw <= 0
    rays = np.column_stack([(uu - intrinsics.cx) / intrinsics.fx, (vv - intrinsics.cy) / intrinsics.fy,
                            np.ones(len(uu))])
    back_sil = np.where(np.isfinite(back[j]), back[j], z_cast[j])
    behind = ~missing & (raw > back_sil + cfg.recover_see_through_m)
    if plane is not None:
        # seen through to the bench behind it: a return beyond the back that is not on the bench is something
        # else behind the model (a wall a misplaced model stands in front of), not evidence of glass
        up = np.asarray(plane[0], np.float64)
        up = up / np.linalg.norm(up)
        h = (rays @ up) * raw + plane[1]
        # the bench as the proposals see it: below their cut (the lowest centimetre of an object is not the bench)
        cut = np.maximum(cfg.recover_min_height_m, cfg.recover_noise_k * noise_a * raw)
        behind &= np.abs(h) <= cut
    if plane is None:
        return GlassEvidence(n, float(missing.mean()), float(behind.mean()), 0.0)
    exclude = np.zeros(depth_m.shape, bool) if occupied is None else occupied.copy()
    exclude[y0:y1, x0:x1] |= sil
    base = bench_missing_share(depth_m, intrinsics, plane, float(np.median(z_cast[j])), exclude, cfg)
    return GlassEvidence(n, float(missing.mean()), float(behind.mean()), base)
