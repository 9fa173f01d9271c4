"""Generic COCO instance-segmentation reader (polygons, uncompressed and compressed RLE).

Layout::

    ANNOTATIONS.json          COCO "instances" file: images, annotations, categories
    IMAGE_ROOT/<file_name>    each image's file_name is relative to IMAGE_ROOT

Masks are decoded with pycocotools exactly as ``COCO.annToMask`` does. COCO carries no
depth and no intrinsics; pass ``intrinsics`` if all images share one camera.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.io import read_rgb
from transgrasp.datasets.sample import Sample, check_index

__all__ = ["CocoDataset", "ann_to_rle", "load_coco_json", "mask_to_rle", "rle_to_mask"]

COCO_LAYOUT = """  ANNOTATIONS.json            COCO instances: {"images", "annotations", "categories"}
  IMAGE_ROOT/<file_name>      one RGB image per entry of "images\""""


def mask_to_rle(mask: np.ndarray) -> dict[str, Any]:
    """(H, W) bool -> compressed COCO RLE with ``counts`` as str (JSON-serialisable)."""
    from pycocotools import mask as mask_utils

    rle = mask_utils.encode(np.asfortranarray(np.asarray(mask, dtype=np.uint8)))
    return {"size": [int(rle["size"][0]), int(rle["size"][1])], "counts": rle["counts"].decode("ascii")}


def rle_to_mask(rle: Mapping[str, Any]) -> np.ndarray:
    """Compressed COCO RLE (counts str or bytes) -> (H, W) bool."""
    from pycocotools import mask as mask_utils

    with warnings.catch_warnings():
        # pycocotools 2.0.x's Cython decoder trips numpy 2's copy-keyword DeprecationWarning; harmless.
        warnings.simplefilter("ignore", DeprecationWarning)
        return mask_utils.decode(dict(rle)).astype(bool)


def ann_to_rle(ann: Mapping[str, Any], height: int, width: int) -> dict[str, Any]:
    """The annotation's segmentation as one compressed RLE (as ``COCO.annToRLE``)."""
    from pycocotools import mask as mask_utils

    seg = ann.get("segmentation")
    if seg is None:
        raise InputError(f"annotation {ann.get('id')} has no 'segmentation'")
    if isinstance(seg, list):
        if not seg:
            raise InputError(f"annotation {ann.get('id')} has an empty polygon list")
        rles = mask_utils.frPyObjects(seg, height, width)
        return mask_utils.merge(rles)
    if isinstance(seg, dict) and isinstance(seg.get("counts"), list):
        return mask_utils.frPyObjects(seg, height, width)
    if isinstance(seg, dict) and "counts" in seg and "size" in seg:
        return dict(seg)
    raise InputError(f"annotation {ann.get('id')}: segmentation must be polygons or RLE, got {type(seg).__name__}")


def load_coco_json(path: str | Path) -> dict[str, Any]:
    """Read and sanity-check a COCO instances file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"COCO annotation file not found: {path}\nexpected layout:\n{COCO_LAYOUT}")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc}); the annotation file is corrupted") from exc
    if not isinstance(data, dict):
        raise InputError(f"{path}: a COCO file is a JSON object with images, annotations, categories")
    missing = [k for k in ("images", "annotations", "categories") if k not in data]
    if missing:
        raise InputError(f"{path}: missing COCO keys {missing}\nexpected layout:\n{COCO_LAYOUT}")
    if not data["images"]:
        raise InputError(f"{path}: the annotation file lists no images (empty annotations)")
    if not data["categories"]:
        raise InputError(f"{path}: the annotation file lists no categories")
    return data


class CocoDataset:
    """COCO instances as :class:`Sample` objects (no depth).

    Args:
        annotation_file: the COCO instances JSON.
        image_root: folder the images' ``file_name`` are relative to (default: the JSON's folder).
        intrinsics: one camera for all images, or None.
        transparent_default: instances without a ``"transparent"`` key count as transparent
            (True: datasets read here are of glassware).
        include_crowd: keep ``iscrowd`` annotations (flagged in ``Sample.iscrowd``).
    """

    def __init__(
        self,
        annotation_file: str | Path,
        image_root: str | Path | None = None,
        intrinsics: CameraIntrinsics | None = None,
        transparent_default: bool = True,
        include_crowd: bool = True,
    ) -> None:
        self.annotation_file = Path(annotation_file)
        self.data = load_coco_json(self.annotation_file)
        self.root = Path(image_root) if image_root is not None else self.annotation_file.parent
        if not self.root.is_dir():
            raise InputError(f"COCO image root not found: {self.root}\nexpected layout:\n{COCO_LAYOUT}")
        self.intrinsics = intrinsics
        self.transparent_default = transparent_default
        self._categories = {int(c["id"]): str(c["name"]) for c in self.data["categories"]}
        self._images = sorted(self.data["images"], key=lambda im: int(im["id"]))
        self._anns: dict[int, list[dict[str, Any]]] = {int(im["id"]): [] for im in self._images}
        for ann in self.data["annotations"]:
            image_id = int(ann["image_id"])
            if image_id not in self._anns:
                raise InputError(
                    f"{self.annotation_file}: annotation {ann.get('id')} refers to unknown image {image_id}"
                )
            if int(ann["category_id"]) not in self._categories:
                raise InputError(
                    f"{self.annotation_file}: annotation {ann.get('id')} has unknown category {ann['category_id']}"
                )
            if ann.get("iscrowd", 0) and not include_crowd:
                continue
            self._anns[image_id].append(ann)
        self._ids = [str(Path(im["file_name"]).with_suffix("")) for im in self._images]
        if len(set(self._ids)) != len(self._ids):
            self._ids = [str(im["id"]) for im in self._images]

    @property
    def ids(self) -> list[str]:
        return list(self._ids)

    @property
    def categories(self) -> dict[int, str]:
        return dict(self._categories)

    def __len__(self) -> int:
        return len(self._images)

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "CocoDataset")
        image = self._images[i]
        path = self.root / image["file_name"]
        if not path.is_file():
            raise InputError(f"image {image['id']} file not found: {path}\nexpected layout:\n{COCO_LAYOUT}")
        rgb = read_rgb(path)
        H, W = rgb.shape[:2]
        h, w = int(image.get("height", H)), int(image.get("width", W))
        if (h, w) != (H, W):
            raise InputError(f"{path} is {W}x{H} but the annotation file says {w}x{h}")
        anns = self._anns[int(image["id"])]
        masks = np.zeros((len(anns), H, W), dtype=bool)
        for k, ann in enumerate(anns):
            masks[k] = rle_to_mask(ann_to_rle(ann, H, W))
        labels = [int(a["category_id"]) for a in anns]
        intr = self.intrinsics
        if intr is not None and intr.shape != (H, W):
            intr = intr.scaled(W, H)
        return Sample(
            sample_id=self._ids[i],
            rgb=rgb,
            depth_raw_m=None,
            depth_gt_m=None,
            normals_gt=None,
            intrinsics=intr,
            masks=masks,
            labels=np.asarray(labels, dtype=np.int64),
            object_ids=np.asarray([int(a.get("id", k + 1)) for k, a in enumerate(anns)], dtype=np.int64),
            label_names=tuple(self._categories[c] for c in labels),
            transparent=np.asarray([bool(a.get("transparent", self.transparent_default)) for a in anns], dtype=bool),
            iscrowd=np.asarray([bool(a.get("iscrowd", 0)) for a in anns], dtype=bool),
            meta={"image_id": int(image["id"]), "file_name": str(image["file_name"])},
        )
