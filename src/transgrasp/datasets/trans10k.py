"""Trans10K (Xie et al. 2020) reader: semantic things/stuff masks -> instances by connected components.

Layout (v1)::

    ROOT/train/images/<name>.jpg            ROOT/train/masks/<name>_mask.png
    ROOT/validation/{easy,hard}/images/...  ROOT/validation/{easy,hard}/masks/...
    ROOT/test/{easy,hard}/images/...        ROOT/test/{easy,hard}/masks/...

v1 masks are colour-coded: black = background, red (255, 0, 0) = "things" (small,
movable transparent objects: cups, bottles, ...), white = "stuff" (windows, glass
walls, ...). The official loader averages the channels (85 = things, 255 = stuff);
we classify by channels so JPEG-like noise and anti-aliasing snap to the nearest
class. Trans10K-v2 (11 fine classes, e.g. ``masks_12/``) works by passing its
``mask_dir`` and ``palette`` (class name -> RGB).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, read_rgb
from transgrasp.datasets.sample import Sample, check_index, masks_from_binary, require_dir

__all__ = ["TRANS10K_V1_PALETTE", "Trans10KDataset", "trans10k_semantic"]

#: v1 class colours (RGB).
TRANS10K_V1_PALETTE: dict[str, tuple[int, int, int]] = {"things": (255, 0, 0), "stuff": (255, 255, 255)}

TRANS10K_LAYOUT = """  ROOT/train/images/<name>.jpg and ROOT/train/masks/<name>_mask.png
  ROOT/{validation,test}/{easy,hard}/images/<name>.jpg and .../masks/<name>_mask.png"""


def trans10k_semantic(mask_rgb: np.ndarray, palette: Mapping[str, tuple[int, int, int]]) -> np.ndarray:
    """(H, W, 3) uint8 colour mask -> (H, W) int class index (0 = background, k = k-th palette entry).

    Each pixel takes the nearest palette colour (or black = background) by squared RGB distance.
    """
    colours = np.asarray([(0, 0, 0), *palette.values()], dtype=np.float64)
    px = np.asarray(mask_rgb, dtype=np.float64).reshape(-1, 1, 3)
    d2 = ((px - colours[None]) ** 2).sum(axis=2)
    return np.argmin(d2, axis=1).reshape(mask_rgb.shape[:2])


class Trans10KDataset:
    """Trans10K images with one instance per connected component of each class.

    Args:
        root: the Trans10K folder.
        split: ``"train"``, ``"validation"`` or ``"test"``.
        difficulty: ``"easy"``, ``"hard"`` or ``"all"`` (validation/test only; train has none).
        mask_dir: name of the mask folder (``"masks"`` for v1).
        palette: class name -> RGB colour of the mask (default v1 things/stuff).
        min_area_px: drop components smaller than this.
    """

    def __init__(
        self,
        root: str | Path,
        split: str = "train",
        difficulty: str = "all",
        mask_dir: str = "masks",
        palette: Mapping[str, tuple[int, int, int]] | None = None,
        min_area_px: int = 1,
    ) -> None:
        self.root = require_dir(root, "Trans10K", TRANS10K_LAYOUT)
        if split not in ("train", "validation", "test"):
            raise InputError(f"Trans10K split must be train, validation or test, got {split!r}")
        if difficulty not in ("easy", "hard", "all"):
            raise InputError(f"Trans10K difficulty must be easy, hard or all, got {difficulty!r}")
        self.palette = dict(palette) if palette is not None else dict(TRANS10K_V1_PALETTE)
        if not self.palette:
            raise InputError("palette must name at least one class")
        self.min_area_px = int(min_area_px)
        split_dir = require_dir(self.root / split, f"Trans10K {split}", TRANS10K_LAYOUT)
        if (split_dir / "images").is_dir():
            groups = [split_dir]
        else:
            wanted = ("easy", "hard") if difficulty == "all" else (difficulty,)
            groups = [split_dir / d for d in wanted if (split_dir / d / "images").is_dir()]
            if not groups:
                raise InputError(f"no images/ folder under {split_dir} (or its easy/hard)\nexpected layout:\n"
                                 f"{TRANS10K_LAYOUT}")
        self._items: list[tuple[str, Path, Path]] = []
        for g in groups:
            masks = require_dir(g / mask_dir, f"Trans10K {mask_dir}", TRANS10K_LAYOUT)
            for img in sorted((g / "images").glob("*.jpg")) + sorted((g / "images").glob("*.png")):
                mask = masks / f"{img.stem}_mask.png"
                if not mask.is_file():
                    raise InputError(f"Trans10K image {img} has no mask {mask}\nexpected layout:\n{TRANS10K_LAYOUT}")
                sid = f"{split}/{g.name}/{img.stem}" if g != split_dir else f"{split}/{img.stem}"
                self._items.append((sid, img, mask))
        if not self._items:
            raise InputError(f"no images found for Trans10K split {split!r} under {split_dir}")
        self._categories = {i + 1: name for i, name in enumerate(self.palette)}

    @property
    def ids(self) -> list[str]:
        return [s for s, _, _ in self._items]

    @property
    def categories(self) -> dict[int, str]:
        return dict(self._categories)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "Trans10KDataset")
        sid, img_path, mask_path = self._items[i]
        rgb = read_rgb(img_path)
        raw = cv2().imread(str(mask_path), cv2().IMREAD_COLOR)
        if raw is None:
            raise InputError(f"{mask_path}: cannot decode the Trans10K mask (corrupted file?)")
        mask_rgb = raw[..., ::-1]
        if mask_rgb.shape[:2] != rgb.shape[:2]:
            raise InputError(f"{mask_path} is {mask_rgb.shape[1]}x{mask_rgb.shape[0]} but {img_path} is "
                             f"{rgb.shape[1]}x{rgb.shape[0]}")
        semantic = trans10k_semantic(mask_rgb, self.palette)
        masks_list, labels = [], []
        for cid in self._categories:
            comps = masks_from_binary(semantic == cid, min_area_px=self.min_area_px)
            masks_list.append(comps)
            labels += [cid] * len(comps)
        H, W = rgb.shape[:2]
        masks = np.concatenate(masks_list) if masks_list else np.zeros((0, H, W), bool)
        return Sample(
            sample_id=sid,
            rgb=rgb,
            depth_raw_m=None,
            depth_gt_m=None,
            normals_gt=None,
            intrinsics=None,
            masks=masks,
            labels=np.asarray(labels, dtype=np.int64),
            object_ids=np.arange(1, len(labels) + 1, dtype=np.int64),
            label_names=tuple(self._categories[c] for c in labels),
            transparent=np.ones(len(labels), dtype=bool),
            meta={"image": str(img_path), "mask": str(mask_path)},
        )
