"""Instance segmentation output handed from perception to depth and grasping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transgrasp.core.errors import InputError

__all__ = ["Instances"]


@dataclass(frozen=True)
class Instances:
    """Detected objects in one image.

    Attributes:
        boxes: (N, 4) float32 ``[x1, y1, x2, y2]`` pixels.
        labels: (N,) int64 category ids (see the dataset's categories; 0 is background).
        scores: (N,) float32 in [0, 1].
        masks: (N, H, W) bool.
        edge_map: (H, W) float32 in [0, 1]: contour probability ``E_mask`` of all
            instances pasted into the image (max over instances).
        image_size: ``(H, W)``.
    """

    boxes: np.ndarray
    labels: np.ndarray
    scores: np.ndarray
    masks: np.ndarray
    edge_map: np.ndarray

    def __post_init__(self) -> None:
        boxes = np.asarray(self.boxes, dtype=np.float32).reshape(-1, 4)
        n = boxes.shape[0]
        labels = np.asarray(self.labels, dtype=np.int64).reshape(-1)
        scores = np.asarray(self.scores, dtype=np.float32).reshape(-1)
        masks = np.asarray(self.masks)
        edge = np.asarray(self.edge_map, dtype=np.float32)
        if edge.ndim != 2:
            raise InputError(f"edge_map must be (H, W), got shape {edge.shape}")
        if masks.size == 0:
            masks = np.zeros((0, *edge.shape), dtype=bool)
        if masks.ndim != 3 or masks.shape[1:] != edge.shape:
            raise InputError(f"masks must be (N, H, W) with (H, W) = edge_map's {edge.shape}, got {masks.shape}")
        if masks.dtype != bool:
            raise InputError(f"masks must be bool, got {masks.dtype}; threshold soft masks first (m > 0.5)")
        for name, arr in (("labels", labels), ("scores", scores), ("masks", masks)):
            if arr.shape[0] != n:
                raise InputError(f"{name} has {arr.shape[0]} entries but boxes has {n}")
        if n and (scores.min() < 0 or scores.max() > 1):
            raise InputError("scores must lie in [0, 1]")
        if edge.size and (np.nanmin(edge) < 0 or np.nanmax(edge) > 1 or not np.all(np.isfinite(edge))):
            raise InputError("edge_map must be finite and lie in [0, 1]")
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "scores", scores)
        object.__setattr__(self, "masks", masks)
        object.__setattr__(self, "edge_map", edge)

    def __len__(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def image_size(self) -> tuple[int, int]:
        return self.edge_map.shape  # type: ignore[return-value]

    @classmethod
    def empty(cls, height: int, width: int) -> Instances:
        return cls(
            np.zeros((0, 4)), np.zeros(0), np.zeros(0), np.zeros((0, height, width), bool), np.zeros((height, width))
        )

    def select(self, keep: np.ndarray) -> Instances:
        """Subset by boolean mask or index array (the edge map is kept as is)."""
        return Instances(self.boxes[keep], self.labels[keep], self.scores[keep], self.masks[keep], self.edge_map)

    def id_image(self) -> np.ndarray:
        """(H, W) uint16 image: instance ``i`` painted as ``i + 1`` (higher scores on top), 0 = none."""
        out = np.zeros(self.image_size, dtype=np.uint16)
        for i in np.argsort(self.scores, kind="stable"):
            out[self.masks[i]] = i + 1
        return out
