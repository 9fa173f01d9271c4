"""Inference: RGB image (plus raw depth for the RGB-D variant) in, :class:`~transgrasp.core.instances.Instances`
(masks, boxes, edge map) out."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from transgrasp.assets import DET_LITE
from transgrasp.checkpoint import CONFIG_NAME, load_weights, resolve_weights_path
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.config import from_dict
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.core.instances import Instances
from transgrasp.perception.config import DetModelConfig
from transgrasp.perception.data import model_input
from transgrasp.perception.model import TransGraspNetDet, build_detector

__all__ = ["SHIPPED_WEIGHTS", "Segmenter", "config_beside", "detections_to_instances", "load_model_config"]

SHIPPED_WEIGHTS = DET_LITE
"""Folder of the detector shipped with the package (``model.safetensors`` + ``config.yaml``)."""


def detections_to_instances(
    pred: Mapping[str, torch.Tensor], image_size: tuple[int, int], score_threshold: float, mask_threshold: float
) -> Instances:
    """One image's Mask R-CNN output (``boxes, labels, scores, masks, edges`` at image size) -> Instances.

    The edge map is the maximum over the kept instances of their pasted contour probabilities
    (zeros when nothing is detected).
    """
    keep = pred["scores"] >= score_threshold
    H, W = image_size
    masks = pred["masks"][keep][:, 0] >= mask_threshold if "masks" in pred else torch.zeros((0, H, W), dtype=torch.bool)
    edges = pred["edges"][keep][:, 0] if "edges" in pred else torch.zeros((0, H, W))
    edge_map = edges.amax(dim=0) if edges.shape[0] else torch.zeros((H, W))
    return Instances(
        boxes=pred["boxes"][keep].detach().cpu().numpy(),
        labels=pred["labels"][keep].cpu().numpy(),
        scores=pred["scores"][keep].detach().clamp(0, 1).cpu().numpy(),
        masks=np.asarray(masks.cpu().numpy(), dtype=bool),  # already bool: no second full-frame copy
        edge_map=edge_map.detach().clamp(0, 1).float().cpu().numpy(),
    )


def load_model_config(path: str | Path) -> DetModelConfig:
    """The detector config saved with a run: the ``model:`` section of ``config.yaml`` (or a bare model config)."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise CheckpointError(f"cannot read the detector config {path}: {exc}") from exc
    if isinstance(data, dict) and "model" in data:
        data = data["model"]
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: expected a mapping with the detector config")
    try:
        return from_dict(DetModelConfig, data)
    except InputError as exc:
        raise CheckpointError(f"{path} is not a detector config: {exc}") from exc


def config_beside(weights: Path) -> Path:
    """The ``config.yaml`` of a weights file: in its folder, or in the run folder above ``checkpoints/step_*``."""
    for folder in (weights.parent, weights.parent.parent.parent):
        if (folder / CONFIG_NAME).is_file():
            return folder / CONFIG_NAME
    raise CheckpointError(f"no {CONFIG_NAME} next to {weights}; the detector needs the config it was trained with")


class Segmenter:
    """TransGraspNet-Det for inference on numpy images of any size.

    >>> seg = Segmenter.from_pretrained("runs/det_lite")     # doctest: +SKIP
    >>> inst = seg(rgb)                                     # (H, W, 3) uint8 -> Instances at (H, W)

    An RGB-D detector (``config.input_channels == "rgbd"``, :attr:`wants_depth`) also needs each image's raw
    sensor depth and intrinsics: ``seg(rgb, frame.depth_m, frame.intrinsics)``; an RGB one ignores them.
    """

    def __init__(self, model: TransGraspNetDet, config: DetModelConfig, device: str | torch.device = "cpu"):
        self.config = config
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()

    @classmethod
    def from_config(cls, config: DetModelConfig, device: str | torch.device = "cpu") -> Segmenter:
        """A randomly initialised detector (for tests and benchmarks)."""
        return cls(build_detector(config), config, device)

    @classmethod
    def from_pretrained(cls, path: str | Path | None = None, device: str | torch.device = "cpu") -> Segmenter:
        """Load weights from a run folder, checkpoint folder or weights file (with its ``config.yaml``).

        ``path=None`` loads the detector shipped with the package.
        """
        if path is None:
            if not (SHIPPED_WEIGHTS / "model.safetensors").is_file():
                raise CheckpointError(
                    "this install ships no detector weights yet; train one with "
                    "`transgrasp train det --config configs/det_lite.yaml --data DIR --out RUN` and pass RUN"
                )
            path = SHIPPED_WEIGHTS
        weights = resolve_weights_path(path)
        config = load_model_config(config_beside(weights))
        model = build_detector(config)
        load_weights(model, weights, what=f"the detector built from {config_beside(weights)}")
        return cls(model, config, device)

    @property
    def wants_depth(self) -> bool:
        """True for an RGB-D detector: every call needs the raw depth and intrinsics beside the RGB."""
        return self.config.input_channels == "rgbd"

    @torch.no_grad()
    def predict(
        self,
        images: Sequence[np.ndarray],
        depths: Sequence[np.ndarray] | None = None,
        intrinsics: Sequence[CameraIntrinsics | np.ndarray] | None = None,
    ) -> list[Instances]:
        """Instances for each (H, W, 3) uint8 RGB image (sizes may differ; outputs are at each input's size).

        Args:
            images: the RGB images.
            depths: for an RGB-D detector (:attr:`wants_depth`), each image's raw sensor depth (H, W) in
                metres, 0 = missing; ignored by an RGB detector.
            intrinsics: each depth's :class:`~transgrasp.core.camera.CameraIntrinsics` (or 3x3 matrix).

        Raises:
            InputError: not (H, W, 3) images; an RGB-D detector without depth or intrinsics for each image.
        """
        if len(images) == 0:
            return []
        if self.wants_depth:
            if depths is None or intrinsics is None:
                raise InputError(
                    "this detector is the RGB-D variant (model.input_channels=rgbd): pass the raw depth and "
                    "intrinsics, predict(images, depths=[frame.depth_m], intrinsics=[frame.intrinsics]) or "
                    "segmenter(rgb, frame.depth_m, frame.intrinsics)"
                )
            if len(depths) != len(images) or len(intrinsics) != len(images):
                raise InputError(
                    f"{len(images)} images but {len(depths)} depths and {len(intrinsics)} intrinsics; give one each"
                )
        tensors = []
        for i, rgb in enumerate(images):
            arr = np.asarray(rgb)
            if arr.ndim != 3 or arr.shape[2] != 3:
                raise InputError(
                    f"image {i} has shape {arr.shape}; the detector needs (H, W, 3) RGB "
                    "(drop alpha with rgb[..., :3], stack grey images to 3 channels)"
                )
            depth = depths[i] if self.wants_depth and depths is not None else None
            K = intrinsics[i] if self.wants_depth and intrinsics is not None else None
            tensors.append(model_input(arr, depth, K, self.config.input_channels).to(self.device))
        cfg = self.config
        # Only detections at or above cfg.score_threshold are returned, so the RoI heads may drop the rest before
        # they paste masks and edges at full image size (~0.1 s a 1280x720 frame on 2 cores). The kept set is the
        # same: score filter, per-class NMS (a box is only suppressed by a higher-scored one) and the top-k cap
        # all keep every detection above the raised threshold that they kept below it. torchvision keeps
        # scores > thresh (float32) and we keep >= score_threshold: the float32 just below it makes them agree.
        heads = self.model.roi_heads
        low = heads.score_thresh
        below = float(np.nextafter(np.float32(cfg.score_threshold), np.float32(-np.inf)))
        heads.score_thresh = max(float(low), below)
        try:
            preds: list[dict[str, Any]] = self.model(tensors)
        finally:
            heads.score_thresh = low
        return [
            detections_to_instances(p, (int(t.shape[-2]), int(t.shape[-1])), cfg.score_threshold, cfg.mask_threshold)
            for p, t in zip(preds, tensors)
        ]

    def __call__(
        self, rgb: np.ndarray, depth_m: np.ndarray | None = None, K: CameraIntrinsics | np.ndarray | None = None
    ) -> Instances:
        """Instances of one image; ``depth_m`` and ``K`` are needed by an RGB-D detector, ignored otherwise."""
        if depth_m is None or K is None:
            return self.predict([rgb])[0]
        return self.predict([rgb], [depth_m], [K])[0]
