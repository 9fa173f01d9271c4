"""Inference: :class:`Completer` turns one RGB-D frame (+ detector priors) into completed depth.

``Completer(rgb, depth_m, edge_map=None, masks=None) -> depth_completed_m`` is the call the
pipeline makes; :meth:`Completer.complete` returns a :class:`CompletionResult` with the network
output and what was kept, and :func:`completed_point_cloud` back-projects a completed depth to a
point cloud with normals through :mod:`transgrasp.geometry`.

Convention: ``rgb`` (H, W, 3) uint8; ``depth_m`` (H, W) float32 planar z in metres, 0 = missing;
``edge_map`` (H, W) float in [0, 1] (``Instances.edge_map``); ``masks`` (N, H, W) or (H, W) bool.
Frames of any size are letterboxed to the network's 320x240 (:class:`~transgrasp.depth.letterbox.Letterbox`)
and every output comes back at the frame's resolution.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import torch

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.config import from_dict
from transgrasp.core.errors import CheckpointError, InputError
from transgrasp.core.frame import RGBDFrame, validate_depth_m, validate_rgb
from transgrasp.core.instances import Instances
from transgrasp.core.io import cv2
from transgrasp.depth.config import CompleterConfig, DepthConfig
from transgrasp.depth.letterbox import Letterbox
from transgrasp.depth.model import DepthCompletionNet, build_depth_net

if TYPE_CHECKING:
    from transgrasp.geometry import PointCloud

__all__ = [
    "Completer",
    "CompletionResult",
    "MissingEdgeMapWarning",
    "check_completion_inputs",
    "completed_point_cloud",
    "merge_with_measured",
    "require_measured_depth",
    "union_mask",
]


class MissingEdgeMapWarning(UserWarning):
    """An EGAG model ran without the detector's edge map (``E_mask = 0``, gating from features only)."""


@dataclass
class CompletionResult:
    """Output of :meth:`Completer.complete`, all at the input frame's resolution.

    Attributes:
        depth_m: (H, W) float32 completed depth (metres).
        depth_network_m: (H, W) float32 raw network prediction before merging with measurements.
        kept_measured: (H, W) bool, pixels where the measured depth was returned unchanged.
        used_edge_map: whether the EGAG saw the detector's edge map.
        notes: human-readable remarks (fallbacks taken).
    """

    depth_m: np.ndarray
    depth_network_m: np.ndarray
    kept_measured: np.ndarray
    used_edge_map: bool
    notes: list[str] = field(default_factory=list)

    def point_cloud(
        self, intrinsics: CameraIntrinsics, mask: np.ndarray | None = None, normals: Literal["image", "knn"] = "image"
    ) -> PointCloud:
        """The completed depth back-projected (see :func:`completed_point_cloud`); ``intrinsics`` of the frame."""
        return completed_point_cloud(self.depth_m, intrinsics, mask, normals=normals)


def union_mask(masks: np.ndarray | None, shape: tuple[int, int], name: str = "masks") -> np.ndarray | None:
    """(H, W) bool union of ``masks`` given as (N, H, W) or (H, W) bool; ``None`` stays ``None``."""
    if masks is None:
        return None
    m = np.asarray(masks)
    if m.dtype != bool:
        raise InputError(f"{name} must be bool, got {m.dtype}; threshold soft masks first (m > 0.5)")
    if m.ndim == 2:
        m = m[None]
    if m.ndim != 3 or m.shape[1:] != tuple(shape):
        raise InputError(f"{name} must be (N, {shape[0]}, {shape[1]}) or {shape} bool, got {m.shape}")
    return np.asarray(m.any(axis=0)) if m.shape[0] else np.zeros(shape, dtype=bool)


def require_measured_depth(depth_m: np.ndarray) -> None:
    """Raise unless ``depth_m`` has a measured pixel: completion fills around what the sensor saw."""
    if not np.any(depth_m > 0):
        raise InputError(
            "depth_m has no valid pixel (all 0 = missing): completion needs measured depth around the objects; "
            "check that the depth stream is on and registered to colour"
        )


def check_completion_inputs(
    rgb: np.ndarray, depth_m: np.ndarray, edge_map: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate the completer's inputs at the boundary; returns ``(rgb, depth_m float32, edge float32 | None)``.

    Raises:
        InputError: a bad RGB image, depth that is not metres (millimetres, integer sensor units,
            NaN), an all-missing depth image, mismatched sizes, or an edge map outside [0, 1].
    """
    rgb = validate_rgb(rgb)
    depth, _ = validate_depth_m(depth_m)
    if rgb.shape[:2] != depth.shape:
        raise InputError(
            f"rgb is {rgb.shape[1]}x{rgb.shape[0]} but depth_m is {depth.shape[1]}x{depth.shape[0]}; "
            "register/resize the depth to the colour image first"
        )
    require_measured_depth(depth)
    edge = None
    if edge_map is not None:
        edge = np.asarray(edge_map, dtype=np.float32)
        if edge.shape != depth.shape:
            raise InputError(f"edge_map is {edge.shape}, expected the frame's {depth.shape}")
        if not np.all(np.isfinite(edge)) or edge.min() < 0 or edge.max() > 1:
            raise InputError("edge_map must be finite and lie in [0, 1] (a contour probability)")
    return rgb, depth, edge


def merge_with_measured(
    predicted_m: np.ndarray, measured_m: np.ndarray, object_mask: np.ndarray | None, dilate_px: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Keep measured depth where it is valid and outside the (dilated) object mask; prediction elsewhere.

    With ``object_mask=None`` there is nothing to protect and the prediction is returned everywhere.
    Returns ``(depth_m, kept)`` with ``kept`` (H, W) bool.
    """
    if object_mask is None:
        return predicted_m.astype(np.float32, copy=True), np.zeros(predicted_m.shape, dtype=bool)
    obj = object_mask
    if dilate_px > 0 and obj.any():
        k = 2 * dilate_px + 1
        obj = cv2().dilate(obj.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    kept = (measured_m > 0) & ~obj
    return np.where(kept, measured_m, predicted_m).astype(np.float32), kept


class Completer:
    """Depth completion with a TransGraspNet-Depth network.

    Args:
        model: the network (eval mode is set here).
        model_input: network input ``(width, height)``.
        cfg: inference options.
    """

    def __init__(
        self,
        model: DepthCompletionNet,
        *,
        model_input: tuple[int, int] = (320, 240),
        cfg: CompleterConfig | None = None,
    ) -> None:
        self.cfg = cfg or CompleterConfig()
        self.device = torch.device(self.cfg.device)
        self.model = model.to(self.device).eval()
        self.input_w, self.input_h = model_input
        self._warned_edges = False

    @classmethod
    def from_config(cls, cfg: DepthConfig) -> Completer:
        """A completer with freshly initialised weights (for tests and benchmarks)."""
        return cls(build_depth_net(cfg.model), model_input=(cfg.model.input_width, cfg.model.input_height),
                   cfg=cfg.completer)

    @classmethod
    def from_pretrained(cls, path: str | Path | None = None, *, device: str | None = None) -> Completer:
        """Load a completer from a run folder, checkpoint folder or ``.safetensors`` file.

        ``path=None`` loads the model shipped with the package (``transgrasp.assets.DEPTH_LITE``).
        The architecture comes from the ``config.yaml`` next to the weights (a run folder's, or the
        first one found walking up from the file); weights load through safetensors only.
        """
        from transgrasp.assets import DEPTH_LITE, shipped
        from transgrasp.checkpoint import load_weights, resolve_weights_path
        from transgrasp.core.errors import CheckpointError

        if path is None:
            if not shipped(DEPTH_LITE):
                raise CheckpointError(
                    f"no shipped depth-completion weights in {DEPTH_LITE}; pass a run from `transgrasp train depth` "
                    "(CLI: --depth-weights RUN) or use the classical fill / raw depth"
                )
            path = DEPTH_LITE

        weights = resolve_weights_path(path)
        cfg = load_depth_config_near(weights)
        if device is not None:
            cfg.completer.device = device
        completer = cls.from_config(cfg)
        load_weights(completer.model, weights, what=f"the depth network ({cfg.model.fusion}) built from its config")
        completer.model.eval()
        return completer

    @property
    def uses_edges(self) -> bool:
        return bool(self.model.uses_edges)

    def complete(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        edge_map: np.ndarray | None = None,
        masks: np.ndarray | None = None,
    ) -> CompletionResult:
        """Complete one frame; see the module docstring for shapes and units."""
        rgb, depth, edge = check_completion_inputs(rgb, depth_m, edge_map)
        obj = union_mask(masks, depth.shape)
        notes: list[str] = []
        if edge is None and self.uses_edges:
            msg = (
                "no edge map given: the Edge-Guided Attention Gate runs with E_mask = 0 (gating from features "
                "only); pass Instances.edge_map from the detector for boundary-guided completion"
            )
            notes.append(msg)
            if not self._warned_edges:
                warnings.warn(msg, MissingEdgeMapWarning, stacklevel=2)
                self._warned_edges = True
        H, W = depth.shape
        lb = Letterbox.fit(W, H, self.input_w, self.input_h)
        rgb_t = torch.from_numpy(lb.to_network(rgb, "linear")).permute(2, 0, 1)[None].float().div_(255.0)
        depth_t = torch.from_numpy(lb.to_network(depth, "nearest"))[None, None]
        edge_t = None if edge is None else torch.from_numpy(lb.to_network(edge, "max"))[None, None]
        threads = torch.get_num_threads()
        if self.cfg.num_threads > 0:
            torch.set_num_threads(self.cfg.num_threads)
        try:
            with torch.inference_mode():
                pred = self.model(
                    rgb_t.to(self.device), depth_t.to(self.device), None if edge_t is None else edge_t.to(self.device)
                )
        finally:
            torch.set_num_threads(threads)
        pred_net = pred[0, 0].float().cpu().numpy()
        pred_frame = lb.to_frame(pred_net, "linear").astype(np.float32)
        if self.cfg.keep_valid_outside_masks:
            out, kept = merge_with_measured(pred_frame, depth, obj, self.cfg.mask_dilate_px)
            if obj is None:
                notes.append("no object masks given: the network's depth is returned at every pixel")
        else:
            out, kept = pred_frame.copy(), np.zeros(depth.shape, dtype=bool)
        return CompletionResult(out, pred_frame, kept, used_edge_map=edge is not None and self.uses_edges, notes=notes)

    def __call__(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        edge_map: np.ndarray | None = None,
        masks: np.ndarray | None = None,
    ) -> np.ndarray:
        """Completed depth (H, W) float32 metres at the frame's resolution."""
        return self.complete(rgb, depth_m, edge_map, masks).depth_m

    def complete_frame(self, frame: RGBDFrame, instances: Instances | None = None) -> CompletionResult:
        """:meth:`complete` on an :class:`RGBDFrame` with the detector's :class:`Instances`."""
        if instances is None:
            return self.complete(frame.rgb, frame.depth_m)
        return self.complete(frame.rgb, frame.depth_m, instances.edge_map, instances.masks)


def load_depth_config_near(weights: Path) -> DepthConfig:
    """The :class:`DepthConfig` sections of the ``config.yaml`` beside ``weights`` (or in a parent folder)."""
    import yaml

    for folder in [weights.parent, *weights.parents][:4]:
        cfg_path = folder / "config.yaml"
        if cfg_path.is_file():
            data = yaml.safe_load(cfg_path.read_text()) or {}
            depth_keys = {"model", "loss", "freeze_stages", "completer"}
            return from_dict(DepthConfig, {k: v for k, v in data.items() if k in depth_keys}, _where=str(cfg_path))
    raise CheckpointError(
        f"no config.yaml next to {weights} (or in its parent folders): the depth network's architecture is unknown; "
        "pass the run folder written by `transgrasp train depth`"
    )


def completed_point_cloud(
    depth_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    mask: np.ndarray | None = None,
    *,
    normals: Literal["image", "knn"] = "image",
    k: int = 16,
) -> PointCloud:
    """Back-project a completed depth image to a camera-frame :class:`~transgrasp.geometry.PointCloud`.

    Args:
        depth_m: (H, W) float32 metres, 0 = missing.
        intrinsics: of ``depth_m``'s resolution.
        mask: optional (H, W) bool region (e.g. one instance); default every valid pixel.
        normals: ``image`` — image-space normals from the depth gradients
            (:func:`transgrasp.geometry.normals_from_depth`); pixels without a defined normal are
            dropped — or ``knn`` — PCA over the k nearest points (:func:`transgrasp.geometry.knn_normals`).
        k: neighbours for ``knn``.

    Returns:
        PointCloud with (N, 3) points and (N, 3) unit normals oriented toward the camera, frame ``"cam"``.
    """
    from transgrasp.geometry import PointCloud, backproject, check_mask, knn_normals, normals_from_depth

    depth, _ = validate_depth_m(depth_m)
    sel = depth > 0
    m = check_mask(mask, depth.shape)
    if m is not None:
        sel &= m
    if normals == "knn":
        points = backproject(depth, intrinsics, mask=sel)
        return PointCloud(points, knn_normals(points, k=k), frame="cam")
    if normals != "image":
        raise InputError(f"normals must be 'image' or 'knn', got {normals!r}")
    n_img = normals_from_depth(depth, intrinsics)
    sel &= np.all(np.isfinite(n_img), axis=-1)
    points = backproject(depth, intrinsics, mask=sel)
    return PointCloud(points, n_img[sel], frame="cam")
