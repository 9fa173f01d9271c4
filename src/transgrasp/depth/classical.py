"""Classical completion baselines: IP-Basic-style morphological fill and OpenCV inpainting.

Both treat the pixels inside the detected masks as holes (a glass surface's raw depth is
missing or sees through to the background, so by default it is dropped, as ClearGrasp does)
together with any missing pixel in the region to fill, and fill them from the surrounding
measurements; measured pixels outside the region are returned unchanged.

* ``ipbasic`` — after Ku et al., "In Defense of Classical Image Processing: Fast Depth Completion
  on the CPU" (IP-Basic, 2018): invert depth so that dilation prefers the nearer surface, dilate with
  a diamond kernel, close small gaps, dilate with growing kernels until the holes are filled, then a
  median and a Gaussian blur inside the holes only; invert back. Written here with OpenCV morphology
  (the reference code targets KITTI LiDAR at 100 m, not hole filling inside masks).
* ``inpaint`` — ``cv2.inpaint`` with the Navier–Stokes method on the float depth (Telea's method on
  float32 overshoots with OpenCV 5.1 here: a constant 0.8 m image came back between -0.7 and 2.2 m).

:class:`ClassicalCompleter` has the :class:`~transgrasp.depth.Completer` call signature, so the
evaluation and the pipeline swap one for the other.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.io import cv2
from transgrasp.depth.inference import check_completion_inputs, require_measured_depth, union_mask

__all__ = ["ClassicalCompleter", "fill_region", "inpaint_fill", "ipbasic_fill"]

_DIAMOND_5 = np.array(
    [[0, 0, 1, 0, 0], [0, 1, 1, 1, 0], [1, 1, 1, 1, 1], [0, 1, 1, 1, 0], [0, 0, 1, 0, 0]], dtype=np.uint8
)
#: Dilation kernels tried in turn (IP-Basic: small dilation, then 7x7 fill, then a large fill); the last repeats.
_FILL_KERNELS = (7, 15, 31)
_MAX_FILL_ROUNDS = 64


def ipbasic_fill(depth_m: np.ndarray, holes: np.ndarray) -> np.ndarray:
    """Fill ``holes`` (H, W) bool of ``depth_m`` (H, W) float32 metres (0 = missing) by IP-Basic morphology.

    Pixels outside ``holes`` are returned unchanged; hole pixels take the (inverted-depth) dilation of
    their surroundings, so a hole is filled from the nearer surface bordering it. Holes not reachable
    from any measured pixel stay 0.
    """
    cv = cv2()
    depth = np.asarray(depth_m, dtype=np.float32)
    known = (depth > 0) & ~holes
    if not known.any():
        return np.where(holes, 0.0, depth).astype(np.float32)
    max_depth = float(depth[known].max()) + 1.0
    inv = np.where(known, max_depth - depth, 0.0).astype(np.float32)
    filled = inv.copy()
    grown = cv.dilate(filled, _DIAMOND_5)
    filled = np.where(filled > 0, filled, grown)
    closed = cv.morphologyEx(filled, cv.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    filled = np.where(filled > 0, filled, closed)
    rounds = 0
    while np.any((filled == 0) & holes) and rounds < _MAX_FILL_ROUNDS:
        k = _FILL_KERNELS[min(rounds, len(_FILL_KERNELS) - 1)]
        grown = cv.dilate(filled, np.ones((k, k), np.uint8))
        filled = np.where(filled > 0, filled, grown)
        rounds += 1
    smooth = cv.medianBlur(filled, 5)
    smooth = np.where(smooth > 0, smooth, filled)
    smooth = cv.GaussianBlur(smooth, (5, 5), 0)
    out_inv = np.where(holes & (filled > 0), smooth, inv)
    out = np.where(out_inv > 0, max_depth - out_inv, 0.0)
    return np.where(holes, out, depth).astype(np.float32)


def inpaint_fill(depth_m: np.ndarray, holes: np.ndarray, radius_px: int = 5) -> np.ndarray:
    """Fill ``holes`` of ``depth_m`` with OpenCV's Navier–Stokes inpainting; other pixels unchanged."""
    cv = cv2()
    depth = np.asarray(depth_m, dtype=np.float32)
    region = holes | (depth <= 0)
    if not (~region).any():
        return np.where(holes, 0.0, depth).astype(np.float32)
    src = np.where(region, 0.0, depth).astype(np.float32)
    out = cv.inpaint(src, region.astype(np.uint8), float(radius_px), cv.INPAINT_NS)
    return np.where(holes, out, depth).astype(np.float32)


def fill_region(
    depth_m: np.ndarray,
    object_mask: np.ndarray | None,
    method: Literal["ipbasic", "inpaint"] = "ipbasic",
    drop_inside_masks: bool = True,
) -> np.ndarray:
    """Complete the holes inside ``object_mask`` (or every hole when it is ``None``).

    Args:
        depth_m: (H, W) float32 metres, 0 = missing.
        object_mask: (H, W) bool union of the detected masks, or None.
        method: ``ipbasic`` or ``inpaint``.
        drop_inside_masks: treat every mask pixel as a hole (raw depth on glass is unreliable);
            otherwise only missing pixels inside the mask are filled.
    """
    missing = depth_m <= 0
    if object_mask is None:
        holes = missing
    else:
        holes = object_mask if drop_inside_masks else object_mask & missing
    if method == "ipbasic":
        return ipbasic_fill(depth_m, holes)
    if method == "inpaint":
        return inpaint_fill(depth_m, holes)
    raise InputError(f"unknown classical method {method!r}; use 'ipbasic' or 'inpaint'")


class ClassicalCompleter:
    """A classical fill with the :class:`~transgrasp.depth.Completer` call signature.

    Args:
        method: ``ipbasic`` (morphological fill) or ``inpaint`` (OpenCV Navier–Stokes).
        drop_inside_masks: see :func:`fill_region`.
    """

    uses_edges = False

    def __init__(self, method: Literal["ipbasic", "inpaint"] = "ipbasic", drop_inside_masks: bool = True) -> None:
        if method not in ("ipbasic", "inpaint"):
            raise InputError(f"unknown classical method {method!r}; use 'ipbasic' or 'inpaint'")
        self.method = method
        self.drop_inside_masks = drop_inside_masks

    def __call__(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        edge_map: np.ndarray | None = None,
        masks: np.ndarray | None = None,
    ) -> np.ndarray:
        """Completed depth (H, W) float32 metres; ``edge_map`` is accepted and not used."""
        _, depth, _ = check_completion_inputs(rgb, depth_m, edge_map)
        return fill_region(depth, union_mask(masks, depth.shape), self.method, self.drop_inside_masks)

    def fill(self, frame: RGBDFrame, masks: np.ndarray | None = None) -> np.ndarray:
        """:meth:`__call__` on an :class:`~transgrasp.core.frame.RGBDFrame`, whose depth was checked when the
        frame was built and is trusted here; ``masks`` (N, H, W) or (H, W) bool as for :meth:`__call__`."""
        require_measured_depth(frame.depth_m)
        return fill_region(frame.depth_m, union_mask(masks, frame.shape), self.method, self.drop_inside_masks)
