"""Real RGB-D captures for evaluation: :func:`load_real` reads every real layout into one sample type.

Layouts :func:`load_real` recognises (see ``shared/real/README.md`` for the public sources)::

    Tracebot (RealSense D435)   ROOT/groundtruth_handeye.txt, ROOT/objects/objects.yaml, ROOT/scenes/NNN/...
                                (ROOT, or one scene ROOT/scenes/NNN)      -> transgrasp.datasets.tracebot
    ClearGrasp real             FOLDER/camera_intrinsics.yaml, FOLDER/<k>-transparent-rgb-img.jpg, ...
                                                                           -> transgrasp.datasets.cleargrasp
    TransGrasp synthetic        DIR/<sample_id>/meta.json, rgb.png, depth_raw.png, depth_gt.png, instances.png
                                (``transgrasp synth``; DIR, or one sample folder)
                                                                           -> transgrasp.datasets.synthetic_real
    plain RGB-D folder          FOLDER/image.png (or rgb.png, color.png), FOLDER/depth.png (uint16 mm),
                                FOLDER/camera_intrinsics.yaml (fx fy cx cy xres yres)

The sample type, :class:`~transgrasp.datasets.real_sample.RealSample` (with its conventions), lives in
:mod:`transgrasp.datasets.real_sample`, below the layout readers. These frames are for evaluation only:
nothing may be trained or tuned on them.

A synthetic dataset is read the same way so that the benchmark can be reported on held-out synthetic
clutter beside the real frames: raw depth = the sensor model's ``depth_raw.png``, true masks = the
transparent objects of ``instances.png`` (opaque distractors are not true objects, so a prediction on one
counts as a false positive), truth from ``meta.json`` poses and vessel records (see
:mod:`transgrasp.datasets.synthetic_real`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.io import read_depth_png, read_rgb
from transgrasp.datasets.real_sample import RealFrames, RealSample

__all__ = ["load_real", "read_sources_line"]

PLAIN_LAYOUT = "FOLDER/image.png (or rgb.png, color.png), FOLDER/depth.png (uint16 mm, 0 = missing), " \
    "FOLDER/camera_intrinsics.yaml (fx fy cx cy xres yres)"
REAL_LAYOUTS = (
    "a Tracebot root (groundtruth_handeye.txt, objects/objects.yaml, scenes/NNN/) or one of its scenes "
    "(scenes/NNN with associations.txt, poses.yaml); a ClearGrasp real folder (camera_intrinsics.yaml, "
    "<k>-transparent-rgb-img.jpg, <k>-transparent-depth-img.exr, <k>-opaque-depth-img.exr, <k>-mask.png); "
    "a TransGrasp synthetic dataset (`transgrasp synth`: DIR/<sample_id>/ with meta.json, rgb.png, depth_raw.png, "
    "depth_gt.png, instances.png) or one of its sample folders; "
    f"or a plain RGB-D folder ({PLAIN_LAYOUT})"
)
"""The known layouts in one line (error messages name them)."""

CLEARGRASP_SOURCE = "ClearGrasp real D415 capture (Sajjan et al. 2020), GitHub gajdosech2/cleargrasp, " \
    "data/sample_dataset/my-val/d415"
_RGB_NAMES = ("image.png", "rgb.png", "color.png", "image.jpg", "rgb.jpg", "color.jpg")


def read_sources_line(path: Path) -> str | None:
    """The "Sources" paragraph of a ``README.md`` at ``path`` or up to two folders above it, if any."""
    for folder in (path, *list(path.resolve().parents)[:2]):
        readme = folder / "README.md"
        if readme.is_file():
            m = re.search(r"^Sources.*?(?:\n\s*\n|\Z)", readme.read_text(errors="replace"), re.M | re.S)
            if m:
                return " ".join(m.group(0).split())
    return None


# ------------------------------------------------------------------ layouts
def _is_tracebot_root(path: Path) -> bool:
    return (path / "scenes").is_dir() and (path / "objects" / "objects.yaml").is_file()


def _is_tracebot_scene(path: Path) -> bool:
    return (path / "poses.yaml").is_file() and (path / "associations.txt").is_file()


def _is_cleargrasp(path: Path) -> bool:
    return any(path.glob("*-transparent-rgb-img.jpg")) or any(path.glob("*/*-transparent-rgb-img.jpg"))


def _plain_rgb(path: Path) -> Path | None:
    return next((path / n for n in _RGB_NAMES if (path / n).is_file()), None)


def load_real(path: str | Path, scene: str | None = None) -> RealFrames:
    """The real frames under ``path``, whichever of the known layouts it is (see the module docstring).

    Args:
        path: a Tracebot root or scene folder, a ClearGrasp real folder, a TransGrasp synthetic dataset
            (or one of its sample folders), or a plain RGB-D folder.
        scene: Tracebot only: the scene to read (``"001"``); default all.

    Raises:
        InputError: the folder is missing or is none of the known layouts (the message lists them).
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"real data folder not found: {path}; give {REAL_LAYOUTS}")
    if _is_tracebot_root(path) or (_is_tracebot_scene(path) and _is_tracebot_root(path.parent.parent)):
        from transgrasp.datasets.tracebot import TracebotDataset

        if _is_tracebot_root(path):
            ds = TracebotDataset(path, scenes=None if scene is None else [scene])
        else:
            if scene is not None and scene != path.name:
                raise InputError(f"{path} is scene {path.name}, not {scene}; drop --scene or give the root")
            ds = TracebotDataset(path.parent.parent, scenes=[path.name])
        return RealFrames(ds.ids, ds.__getitem__, "tracebot", ds.source)
    if scene is not None:
        raise InputError(f"a scene ({scene}) can only be chosen in a Tracebot root; {path} is not one")
    if _is_cleargrasp(path):
        return _cleargrasp_frames(path)
    from transgrasp.datasets.synthetic_real import is_synthetic_root, is_synthetic_sample, synthetic_frames

    if is_synthetic_sample(path) or is_synthetic_root(path):
        return synthetic_frames(path)
    if _plain_rgb(path) is not None and (path / "depth.png").is_file():
        return _plain_frames(path)
    raise InputError(f"{path} is not a known real layout; expected {REAL_LAYOUTS}")


def _cleargrasp_frames(path: Path) -> RealFrames:
    from transgrasp.datasets.cleargrasp import ClearGraspRealDataset

    ds = ClearGraspRealDataset(path)
    prefix = path.resolve().name

    def load(i: int) -> RealSample:
        s = ds[i]
        assert s.intrinsics is not None and s.depth_raw_m is not None  # the ClearGrasp real reader gives both
        inside = s.masks.any(axis=0)
        gt = None if s.depth_gt_m is None else np.where(inside, s.depth_gt_m, 0.0).astype(np.float32)
        return RealSample(
            name=f"{prefix}/{s.sample_id}",
            frame=RGBDFrame(s.rgb, s.depth_raw_m, s.intrinsics),
            masks=s.masks,
            object_names=s.label_names,
            depth_gt_m=gt,
            source=CLEARGRASP_SOURCE,
            meta={**s.meta, "layout": "cleargrasp-real", "depth_gt": "opaque-depth-img.exr inside the mask"},
        )

    return RealFrames([f"{prefix}/{sid}" for sid in ds.ids], load, "cleargrasp-real", CLEARGRASP_SOURCE)


def _plain_frames(path: Path) -> RealFrames:
    rgb_path = _plain_rgb(path)
    assert rgb_path is not None  # checked by the caller
    intr_path = path / "camera_intrinsics.yaml"
    if not intr_path.is_file():
        raise InputError(f"{path}: no camera_intrinsics.yaml; a plain RGB-D folder needs {PLAIN_LAYOUT}")
    source = read_sources_line(path) or f"plain RGB-D folder {path}"
    name = path.resolve().name

    def load(i: int) -> RealSample:
        rgb = read_rgb(rgb_path)
        depth = read_depth_png(path / "depth.png", depth_scale=1000.0)
        H, W = depth.shape
        intr = CameraIntrinsics.from_cleargrasp_yaml(intr_path, width=W, height=H)
        return RealSample(
            name=name,
            frame=RGBDFrame(rgb, depth, intr),
            masks=np.zeros((0, H, W), bool),
            object_names=(),
            source=source,
            meta={"layout": "plain", "rgb": str(rgb_path), "depth": str(path / "depth.png"), "truth": "none"},
        )

    return RealFrames([name], load, "plain", source)
