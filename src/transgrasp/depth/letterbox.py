"""Bring frames of any size and aspect ratio to the network's fixed input, and back.

The network runs at one size (320x240 by default). A frame is scaled by one factor ``s`` (the
largest that fits) and centred with zero padding — padding is "missing depth", so a 1280x720 frame
is seen undistorted — and the network output is cropped and resized back to the frame.

Convention: pixel centres at integer coordinates; a resize by ``s`` maps ``u -> (u + 0.5) s - 0.5``
(OpenCV's ``resize``), then the padding shifts by ``(pad_x, pad_y)``. The network-resolution
intrinsics follow the same rule (:meth:`Letterbox.intrinsics`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2

__all__ = ["Letterbox"]


@dataclass(frozen=True)
class Letterbox:
    """Scale-and-pad mapping from an ``in_w x in_h`` frame to an ``out_w x out_h`` network input.

    Attributes:
        in_w, in_h: frame size in pixels.
        out_w, out_h: network input size.
        scale: frame-to-network scale ``s`` (the same along x and y).
        inner_w, inner_h: size of the scaled frame inside the network input.
        pad_x, pad_y: left and top padding in network pixels.
    """

    in_w: int
    in_h: int
    out_w: int
    out_h: int
    scale: float
    inner_w: int
    inner_h: int
    pad_x: int
    pad_y: int

    @classmethod
    def fit(cls, in_w: int, in_h: int, out_w: int, out_h: int) -> Letterbox:
        """The letterbox that fits an ``in_w x in_h`` frame into ``out_w x out_h`` without distortion."""
        if min(in_w, in_h, out_w, out_h) <= 0:
            raise InputError(f"cannot letterbox {in_w}x{in_h} into {out_w}x{out_h}: sizes must be positive")
        scale = min(out_w / in_w, out_h / in_h)
        inner_w = min(out_w, max(1, round(in_w * scale)))
        inner_h = min(out_h, max(1, round(in_h * scale)))
        return cls(in_w, in_h, out_w, out_h, scale, inner_w, inner_h, (out_w - inner_w) // 2, (out_h - inner_h) // 2)

    @property
    def is_identity(self) -> bool:
        return (self.in_w, self.in_h) == (self.out_w, self.out_h)

    def to_network(self, image: np.ndarray, interpolation: str = "linear") -> np.ndarray:
        """Resize ``image`` (H, W) or (H, W, C) to the network input, zero padded.

        ``interpolation``: ``linear`` (RGB, soft maps), ``nearest`` (depth with holes, masks: no mixing of
        missing and measured values), ``area`` (down-sampled soft maps), ``max`` (edge maps: a thin
        contour survives down-sampling; dilate then nearest).
        """
        if image.shape[:2] != (self.in_h, self.in_w):
            raise InputError(f"image is {image.shape[1]}x{image.shape[0]}, letterbox expects {self.in_w}x{self.in_h}")
        if self.is_identity:
            return image.copy()
        src = image
        if interpolation == "max":
            if self.scale < 1:
                k = max(1, int(np.ceil(1.0 / self.scale)))
                src = cv2().dilate(image, np.ones((k, k), np.uint8))
            interpolation = "nearest"
        resized = _resize(src, self.inner_w, self.inner_h, interpolation)
        out = np.zeros((self.out_h, self.out_w, *image.shape[2:]), dtype=image.dtype)
        out[self.pad_y : self.pad_y + self.inner_h, self.pad_x : self.pad_x + self.inner_w] = resized
        return out

    def to_frame(self, image: np.ndarray, interpolation: str = "linear") -> np.ndarray:
        """Crop the padding off a network-resolution map and resize it back to the frame size."""
        if image.shape[:2] != (self.out_h, self.out_w):
            raise InputError(f"map is {image.shape[1]}x{image.shape[0]}, network size is {self.out_w}x{self.out_h}")
        if self.is_identity:
            return image.copy()
        crop = image[self.pad_y : self.pad_y + self.inner_h, self.pad_x : self.pad_x + self.inner_w]
        return _resize(np.ascontiguousarray(crop), self.in_w, self.in_h, interpolation)

    def intrinsics(self, intrinsics: CameraIntrinsics) -> CameraIntrinsics:
        """Intrinsics of the network input (scaled as the image, principal point shifted by the padding)."""
        if intrinsics.shape != (self.in_h, self.in_w):
            raise InputError(
                f"intrinsics are for {intrinsics.width}x{intrinsics.height}, the frame is {self.in_w}x{self.in_h}"
            )
        inner = intrinsics.scaled(self.inner_w, self.inner_h)
        return CameraIntrinsics(
            inner.fx, inner.fy, inner.cx + self.pad_x, inner.cy + self.pad_y, self.out_w, self.out_h
        )


def _resize(image: np.ndarray, width: int, height: int, interpolation: str) -> np.ndarray:
    flags = {"linear": "INTER_LINEAR", "nearest": "INTER_NEAREST", "area": "INTER_AREA"}
    if interpolation not in flags:
        raise InputError(f"unknown interpolation {interpolation!r}; use one of {sorted(flags)} or 'max'")
    cv = cv2()
    src = image.astype(np.uint8) if image.dtype == bool else image
    out = cv.resize(src, (width, height), interpolation=getattr(cv, flags[interpolation]))
    if image.ndim == 3 and out.ndim == 2:
        out = out[..., None]
    return out.astype(bool) if image.dtype == bool else out
