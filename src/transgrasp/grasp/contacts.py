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

import functools
from dataclasses import dataclass

import numpy as np

from transgrasp.grasp.gripper import GripperConfig, chunked_crops, local_planes

__all__ = ["JawContacts", "dense_row_sums", "jaw_contacts", "revolution_contact_cloud"]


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
    n_pts = len(pts)
    d = np.asarray(depths_m, dtype=np.float32)
    w = np.asarray(widths_m, dtype=np.float32)
    half_fw = np.float32(gripper.finger_width_m / 2)
    pts32, nrm32 = pts.astype(np.float32), nrm.astype(np.float32)
    pts_T = np.ascontiguousarray(pts32.T)
    R32, t32 = rotations.astype(np.float32), translations.astype(np.float32)
    best = np.full((n, 2), -np.inf, dtype=np.float32)
    # Only points inside a grasp's footprint matter, and the footprint lies in the sphere around its box (plus 10 µm
    # for float32 rounding); grasps go in chunks of compact spheres, each against its crop of the cloud.
    L = gripper.finger_length_m
    approach = rotations[:, :, 0]
    centres = translations + (np.asarray(depths_m, dtype=np.float64) - L / 2)[:, None] * approach
    half_w64 = np.asarray(widths_m, dtype=np.float64) / 2
    radius = np.sqrt((L / 2) ** 2 + half_w64**2 + (gripper.finger_width_m / 2) ** 2) + 1e-5
    chunk = int(np.clip(_CONTACT_BLOCK // max(n_pts, 1), 8, 256))
    grasp_parts: list[np.ndarray] = []
    col_parts: list[np.ndarray] = []
    side_parts: list[np.ndarray] = []
    for c, sub in chunked_crops(centres, radius, pts, chunk):
        if sub.size == 0:
            continue
        q = local_planes(pts_T[:, sub], R32[c], t32[c])
        x, y = q[:, 0], q[:, 1]
        foot = (x <= d[c, None]) & (x >= (d[c] - L)[:, None]) & (np.abs(q[:, 2]) <= half_fw)
        foot &= np.abs(y) < (w[c] / 2)[:, None]
        # the footprint's entries (row-major, as np.flatnonzero of the mask) and their y: the extremes and patches
        # below look at these alone (a fifth of the crop or less) instead of at the whole (C, M) planes
        rows, cols = np.divmod(np.flatnonzero(foot), sub.size)
        y_f = y[rows, cols]
        per_row = np.bincount(rows, minlength=len(c))
        n_between[c] = per_row
        # side 0 closes along -y (its key is -y), side 1 along +y; the patch is the footprint within patch_tol_m of
        # the key's maximum (-inf where the footprint is empty)
        top0 = np.full(len(c), -np.inf, dtype=np.float32)
        top1 = np.full(len(c), -np.inf, dtype=np.float32)
        if rows.size:
            present = np.flatnonzero(per_row)
            starts = np.searchsorted(rows, present)
            top0[present] = -np.minimum.reduceat(y_f, starts)
            top1[present] = np.maximum.reduceat(y_f, starts)
        best[c, 0], best[c, 1] = top0, top1
        for side, patch in enumerate((-y_f >= (top0 - patch_tol_m)[rows], y_f >= (top1 - patch_tol_m)[rows])):
            at = np.flatnonzero(patch)
            grasp_parts.append(c[rows[at]])
            col_parts.append(sub[cols[at]])
            side_parts.append(np.full(at.size, side, dtype=np.int64))
    grasp_i = np.concatenate(grasp_parts) if grasp_parts else np.zeros(0, dtype=np.int64)
    col = np.concatenate(col_parts) if col_parts else np.zeros(0, dtype=np.int64)
    side_i = np.concatenate(side_parts) if side_parts else np.zeros(0, dtype=np.int64)
    row = 2 * grasp_i + side_i
    by_row = np.argsort(row * n_pts + col, kind="stable")
    row, col, grasp_i, side_i = row[by_row], col[by_row], grasp_i[by_row], side_i[by_row]
    # each normal turned toward its pad (+1 where it faces the +closing pad, 0 counting as +1), then averaged
    nrm_k = nrm32[col]
    facing = np.sign(np.einsum("ki,ki->k", nrm_k, R32[grasp_i, :, 1]))
    facing[facing == 0] = 1.0
    turn = np.where(side_i == 1, np.float32(1.0), np.float32(-1.0)) * facing
    values = np.concatenate([pts32[col], turn[:, None] * nrm_k], axis=1)
    sums = dense_row_sums(row, col, values, 2 * n, n_pts)
    cnt = np.maximum(np.bincount(row, minlength=2 * n).astype(np.float32)[:, None], 1.0)
    pos = sums[:, :3] / cnt
    nsum = sums[:, 3:]
    norm = np.linalg.norm(nsum, axis=1, keepdims=True)
    top = best.reshape(-1)
    ok = np.isfinite(top) & (norm[:, 0] > 1e-6)
    out_p[:] = np.where(ok[:, None], pos, np.nan).reshape(n, 2, 3)
    out_n[:] = np.where(ok[:, None], nsum / np.maximum(norm, 1e-12), np.nan).reshape(n, 2, 3)
    found = np.isfinite(out_p).all(axis=2)
    valid = found.all(axis=1) & ((best[:, 0] + best[:, 1]) > min_separation_m)
    return JawContacts(out_p, out_n, valid, n_between)


_CONTACT_BLOCK = 2**17
"""About this many (grasp, point) pairs per dense block in :func:`jaw_contacts` (grasps per block: this / points)."""


_PAIRWISE_BLOCK = 128
"""numpy's ``PW_BLOCKSIZE``: rows longer than this are summed as two halves (see :func:`dense_row_sums`)."""


_ROW_SUM_BATCH = 2**15
""":func:`dense_row_sums` works through at most about this many entries at a time."""

_SplitTree = int | tuple["_SplitTree", "_SplitTree"]
"""A leaf block's index, or the (left, right) halves numpy sums separately."""


@functools.lru_cache(maxsize=64)
def _pairwise_blocks(n: int) -> tuple[np.ndarray, np.ndarray, _SplitTree]:
    """numpy's pairwise split of a length-``n`` row: leaf block starts, lengths, and the split tree of block ids."""
    starts: list[int] = []
    lengths: list[int] = []

    def split(lo: int, m: int) -> _SplitTree:
        if m <= _PAIRWISE_BLOCK:
            starts.append(lo)
            lengths.append(m)
            return len(starts) - 1
        half = m // 2
        half -= half % 8
        return split(lo, half), split(lo + half, m - half)

    tree = split(0, n)
    return np.asarray(starts, dtype=np.int64), np.asarray(lengths, dtype=np.int64), tree


def dense_row_sums(rows: np.ndarray, cols: np.ndarray, values: np.ndarray, n_rows: int, n_cols: int) -> np.ndarray:
    """(n_rows, ch) float32: per channel ``k``, ``dense_k.sum(axis=1)`` of the C-contiguous float32 (n_rows, n_cols)
    array ``dense_k`` holding ``values[:, k]`` at ``(rows, cols)`` and zeros elsewhere; bit for bit, never built.

    Entries must be sorted by ``(row, col)`` with no repeats. numpy sums a contiguous float32 row pairwise
    (``pairwise_sum`` in numpy's ``loops_utils.h.src``): halves down to blocks of at most 128, each block in 8
    interleaved accumulators combined as ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))``, then the ``len % 8`` tail added in
    order. Adding an exact zero changes no float, so the dense sum is that same tree over the nonzero entries only;
    this replays it on them (numpy has no sparse sum that rounds like its dense one). A test checks it against
    ``np.sum`` on random sparse rows of many lengths.
    """
    ch = values.shape[1]
    if len(rows) > _ROW_SUM_BATCH:  # rows are independent: bound the working memory by summing them in batches
        cut = np.searchsorted(rows, rows[_ROW_SUM_BATCH], side="left")
        if 0 < cut < len(rows):
            return dense_row_sums(rows[:cut], cols[:cut], values[:cut], n_rows, n_cols) + dense_row_sums(
                rows[cut:], cols[cut:], values[cut:], n_rows, n_cols)
    out = np.zeros((ch, n_rows), dtype=np.float32)
    if len(rows) == 0:
        return out.T
    starts, lengths, tree = _pairwise_blocks(n_cols)
    n_blocks = len(starts)
    blk = np.searchsorted(starts, cols, side="right") - 1
    off = cols - starts[blk]
    main = lengths[blk] - lengths[blk] % 8
    row_blocks, rb = _sorted_unique(rows * n_blocks + blk)  # non-decreasing: entries are in (row, col) order
    # channels first: 1-D fancy indexing per channel is several times faster than on (K, ch) rows
    v = np.ascontiguousarray(values.T, dtype=np.float32)
    # the 8 accumulators of each (row, block): lane j adds offsets j, j+8, j+16, ... in order; then the tail (offsets
    # past the last multiple of 8), in order
    in_lane = off < main
    step = np.where(in_lane, off // 8, 2 * _PAIRWISE_BLOCK + off - main)  # lanes' steps first, then the tail's
    by_step = np.argsort(step.astype(np.int16), kind="stable")  # small keys: numpy's radix sort
    step, slot, rb_s, v = step[by_step], (rb * 8 + off % 8)[by_step], rb[by_step], v[:, by_step]
    bounds = np.flatnonzero(np.diff(step)) + 1
    lanes = np.zeros((ch, len(row_blocks) * 8), dtype=np.float32)
    res = np.zeros((ch, 0), dtype=np.float32)
    for lo, hi in zip(np.concatenate([[0], bounds]), np.concatenate([bounds, [len(step)]]), strict=True):
        tail = step[lo] >= 2 * _PAIRWISE_BLOCK
        if tail and res.shape[1] == 0:
            res = _combine_lanes(lanes)
        acc, idx = (res, rb_s[lo:hi]) if tail else (lanes, slot[lo:hi])  # one entry per slot per step: no repeats
        for k in range(ch):
            acc[k][idx] += v[k, lo:hi]
    if res.shape[1] == 0:
        res = _combine_lanes(lanes)
    # the blocks of a row, added up along numpy's split tree
    present_rows, row_of = _sorted_unique(row_blocks // n_blocks)
    flat = np.zeros((ch, len(present_rows) * n_blocks), dtype=np.float32)
    at = row_of * n_blocks + row_blocks % n_blocks
    for k in range(ch):
        flat[k][at] = res[k]
    per_block = flat.reshape(ch, len(present_rows), n_blocks)

    def total(node: _SplitTree) -> np.ndarray:
        if isinstance(node, int):
            return per_block[:, :, node]
        return total(node[0]) + total(node[1])

    out[:, present_rows] = total(tree)
    return out.T


def _sorted_unique(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)`` of non-decreasing ``keys``, without sorting."""
    new = np.ones(keys.size, dtype=bool)
    new[1:] = keys[1:] != keys[:-1]
    return keys[new], np.cumsum(new) - 1


def _combine_lanes(lanes: np.ndarray) -> np.ndarray:
    """numpy's ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))`` of (ch, 8 B) lane sums -> (ch, B)."""
    r = lanes.reshape(lanes.shape[0], -1, 8)
    return ((r[:, :, 0] + r[:, :, 1]) + (r[:, :, 2] + r[:, :, 3])) + (
        (r[:, :, 4] + r[:, :, 5]) + (r[:, :, 6] + r[:, :, 7])
    )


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
