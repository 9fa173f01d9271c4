"""Our synthetic dataset format (issue 3's contract): the writer and the reader, one definition.

Layout::

    DIR/annotations.json        COCO instances; images[i].file_name = "<sample_id>/rgb.png";
                                segmentation as compressed RLE; bbox [x, y, w, h]; area; iscrowd 0;
                                extra keys per annotation: object_id (= value in instances.png), transparent
    DIR/<sample_id>/rgb.png          8-bit RGB
    DIR/<sample_id>/depth_raw.png    16-bit, metres x depth_scale (sensor model; 0 = no return)
    DIR/<sample_id>/depth_gt.png     16-bit, metres x depth_scale (0 = no ground truth)
    DIR/<sample_id>/normals_gt.png   16-bit RGB = (n + 1) / 2 x 65535 for camera-frame (x, y, z); 0,0,0 = none
    DIR/<sample_id>/instances.png    16-bit instance ids, 0 = background
    DIR/<sample_id>/meta.json        intrinsics {fx fy cx cy width height}, depth_scale, T_world_cam 4x4,
                                     scenario, seed, objects [{id, type, catalogue name, dims, fill_fraction,
                                     liquid, T_world_obj, mass_kg, com_obj, transparent}], ...

Writes are atomic per sample: everything lands in a hidden temporary folder beside
the target which is renamed to ``DIR/<sample_id>`` only when complete, so a sample
folder either exists whole or not at all (``sample_complete`` is then a cheap check
for resuming and ``check_sample`` a full decode).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import validate_depth_m, validate_rgb
from transgrasp.core.io import (
    atomic_dir,
    atomic_save_json,
    atomic_write_text,
    cv2,
    read_depth_png,
    read_rgb,
    write_depth_png,
    write_rgb,
)
from transgrasp.datasets.coco import load_coco_json, mask_to_rle, rle_to_mask
from transgrasp.datasets.sample import Sample, check_index, instances_from_id_image

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "SAMPLE_FILES",
    "SYNTH_CATEGORIES",
    "SynthDataset",
    "build_coco",
    "category_of",
    "check_sample",
    "decode_normals",
    "encode_normals",
    "list_samples",
    "merge_annotations",
    "read_sample",
    "sample_complete",
    "write_annotations",
    "write_sample",
]

FORMAT_NAME = "transgrasp-synth"
FORMAT_VERSION = 1

#: Category names in id order (id = index + 1): the vessel kinds of ``transgrasp.labware.KINDS`` (kept equal
#: by a test; datasets may not import labware), then opaque distractors.
SYNTH_CATEGORIES: tuple[str, ...] = (
    "beaker",
    "graduated_cylinder",
    "test_tube",
    "erlenmeyer",
    "reagent_bottle",
    "volumetric_flask",
    "distractor",
)

SAMPLE_FILES = ("rgb.png", "depth_raw.png", "depth_gt.png", "normals_gt.png", "instances.png", "meta.json")

SYNTH_LAYOUT = """  DIR/annotations.json               COCO instances (RLE), file_name = "<sample_id>/rgb.png"
  DIR/<sample_id>/rgb.png            8-bit RGB
  DIR/<sample_id>/depth_raw.png      16-bit, metres x depth_scale
  DIR/<sample_id>/depth_gt.png       16-bit, metres x depth_scale
  DIR/<sample_id>/normals_gt.png     16-bit RGB, (n + 1) / 2 x 65535
  DIR/<sample_id>/instances.png      16-bit instance ids, 0 = background
  DIR/<sample_id>/meta.json          intrinsics, depth_scale, T_world_cam, objects, ..."""

_INTRINSICS_KEYS = ("fx", "fy", "cx", "cy", "width", "height")
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_NORMAL_TOL = 0.05  # a decoded normal whose length is off 1 by more than this is "no normal"


# -------------------------------------------------------------- encodings
def encode_normals(normals: np.ndarray) -> np.ndarray:
    """(H, W, 3) unit normals (NaN or zero = none) -> (H, W, 3) uint16 ``round((n + 1) / 2 * 65535)``, none = 0."""
    n = np.asarray(normals, dtype=np.float64)
    if n.ndim != 3 or n.shape[2] != 3:
        raise InputError(f"normals must be (H, W, 3), got shape {n.shape}")
    finite = np.asarray(np.isfinite(n).all(axis=2))
    length = np.linalg.norm(np.where(finite[..., None], n, 0.0), axis=2)
    valid = finite & (np.abs(length - 1.0) <= _NORMAL_TOL)
    not_unit = finite & (length > 0) & ~valid
    if np.any(not_unit):
        bad = int(not_unit.sum())
        raise InputError(f"normals has {bad} vectors that are not unit length; normalise them (NaN or 0 = none)")
    out = np.zeros(n.shape, dtype=np.uint16)
    enc = np.round((np.clip(n[valid], -1.0, 1.0) + 1.0) * 0.5 * 65535.0)
    out[valid] = enc.astype(np.uint16)
    return out


def decode_normals(encoded: np.ndarray) -> np.ndarray:
    """Inverse of :func:`encode_normals`: (H, W, 3) float32 unit normals, NaN where none."""
    enc = np.asarray(encoded)
    if enc.ndim != 3 or enc.shape[2] != 3 or enc.dtype != np.uint16:
        raise InputError(f"encoded normals must be (H, W, 3) uint16, got {enc.dtype} {enc.shape}")
    n = enc.astype(np.float64) / 65535.0 * 2.0 - 1.0
    length = np.linalg.norm(n, axis=2)
    valid = np.abs(length - 1.0) <= _NORMAL_TOL
    out = np.full(n.shape, np.nan, dtype=np.float32)
    out[valid] = (n[valid] / length[valid, None]).astype(np.float32)
    return out


def category_of(obj: Mapping[str, Any], categories: Sequence[str] = SYNTH_CATEGORIES) -> str:
    """Category name of one ``meta.json`` object: its ``category`` or ``type``; opaque unknowns are distractors."""
    name = str(obj.get("category", obj.get("type", "")))
    if name in categories:
        return name
    if not obj.get("transparent", True) and "distractor" in categories:
        return "distractor"
    raise InputError(
        f"object {obj.get('id')} has type {name!r}, which is not a category ({', '.join(categories)}); "
        "give it a known 'type' or 'category', or mark it transparent: false to count as a distractor"
    )


# ------------------------------------------------------------------ writer
def _check_sample_id(sample_id: str) -> str:
    if not isinstance(sample_id, str) or not _ID_RE.match(sample_id):
        raise InputError(
            f"sample id {sample_id!r} is not a plain folder name; use letters, digits, '_', '-', '.' (e.g. '000012')"
        )
    return sample_id


def _check_meta(meta: Mapping[str, Any], shape: tuple[int, int], instance_ids: np.ndarray) -> dict[str, Any]:
    if not isinstance(meta, Mapping):
        raise InputError(f"meta must be a mapping, got {type(meta).__name__}")
    if "intrinsics" not in meta:
        raise InputError("meta needs 'intrinsics' {fx, fy, cx, cy, width, height}")
    intr_d = meta["intrinsics"]
    if isinstance(intr_d, CameraIntrinsics):
        intr = intr_d
    else:
        missing = [k for k in _INTRINSICS_KEYS if k not in intr_d]
        if missing:
            raise InputError(f"meta['intrinsics'] lacks {missing}; give fx, fy, cx, cy, width, height")
        intr = CameraIntrinsics(**{k: intr_d[k] for k in _INTRINSICS_KEYS})
    if intr.shape != shape:
        raise InputError(f"meta intrinsics are {intr.width}x{intr.height} but the images are {shape[1]}x{shape[0]}")
    objects = list(meta.get("objects", []))
    ids: list[int] = []
    for obj in objects:
        if "id" not in obj:
            raise InputError(f"every meta object needs an 'id' (its value in instances.png); got keys {sorted(obj)}")
        oid = int(obj["id"])
        if not 1 <= oid <= 65535:
            raise InputError(f"object id {oid} must be in 1..65535 (16-bit instances.png, 0 = background)")
        ids.append(oid)
        category_of(obj)
    if len(set(ids)) != len(ids):
        raise InputError(f"meta object ids must be unique, got {ids}")
    present = set(np.unique(instance_ids).tolist()) - {0}
    unknown = sorted(present - set(ids))
    if unknown:
        raise InputError(f"instances.png has ids {unknown} that no meta object describes; add them to meta['objects']")
    out = dict(meta)
    out["intrinsics"] = intr.to_dict()
    return out


def write_sample(
    root: str | Path,
    sample_id: str,
    *,
    rgb: np.ndarray,
    depth_raw_m: np.ndarray,
    depth_gt_m: np.ndarray,
    normals_gt: np.ndarray,
    instance_ids: np.ndarray,
    meta: Mapping[str, Any],
    depth_scale: float = 1000.0,
    overwrite: bool = False,
) -> Path:
    """Write one sample folder ``root/<sample_id>/`` atomically; returns its path.

    Args:
        root: dataset folder (created if missing).
        sample_id: folder name, e.g. ``"000012"``.
        rgb: (H, W, 3) uint8.
        depth_raw_m, depth_gt_m: (H, W) float32 metres, 0 = missing.
        normals_gt: (H, W, 3) unit camera-frame normals, NaN (or 0) = none.
        instance_ids: (H, W) integer ids, 0 = background; each id must be a ``meta["objects"][k]["id"]``.
        meta: ``intrinsics`` plus whatever the scene records (``T_world_cam``, scenario, seed, objects...).
        depth_scale: uint16 units per metre for both depth PNGs (1000 = millimetres).
        overwrite: replace an existing sample folder (otherwise an existing one is an error).

    The folder appears only when every file is written (temporary folder + rename).
    """
    _check_sample_id(sample_id)
    rgb = validate_rgb(rgb)
    shape = rgb.shape[:2]
    raw, _ = validate_depth_m(depth_raw_m, name="depth_raw_m")
    gt, _ = validate_depth_m(depth_gt_m, name="depth_gt_m")
    ids = np.asarray(instance_ids)
    if not np.issubdtype(ids.dtype, np.integer):
        raise InputError(f"instance_ids must be an integer image, got {ids.dtype}")
    for name, arr in (("depth_raw_m", raw), ("depth_gt_m", gt), ("instance_ids", ids)):
        if arr.shape != shape:
            raise InputError(f"{name} is {arr.shape} but rgb is {shape}; all images of a sample share one size")
    if ids.min(initial=0) < 0 or ids.max(initial=0) > 65535:
        raise InputError("instance_ids must lie in 0..65535 (16-bit PNG)")
    enc_normals = encode_normals(normals_gt)
    if enc_normals.shape[:2] != shape:
        raise InputError(f"normals_gt is {enc_normals.shape[:2]} but rgb is {shape}")
    meta_out = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "sample_id": sample_id,
                "depth_scale": float(depth_scale)}
    meta_out.update({k: v for k, v in _check_meta(meta, shape, ids).items() if k not in meta_out})

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    if not os.access(root, os.W_OK):
        raise InputError(f"dataset folder is not writable: {root}")
    target = root / sample_id
    if target.exists() and not overwrite:
        raise InputError(f"sample folder already exists: {target}; pass overwrite=True to replace it")
    with atomic_dir(target) as tmp:  # staged as .<id>.<random>.tmp, renamed in when every file is written
        write_rgb(tmp / "rgb.png", rgb)
        write_depth_png(tmp / "depth_raw.png", raw, depth_scale)
        write_depth_png(tmp / "depth_gt.png", gt, depth_scale)
        _imwrite(tmp / "normals_gt.png", np.ascontiguousarray(enc_normals[..., ::-1]))  # OpenCV stores BGR
        _imwrite(tmp / "instances.png", ids.astype(np.uint16))
        try:
            atomic_save_json(tmp / "meta.json", meta_out)
        except (TypeError, ValueError) as exc:
            raise InputError(f"meta is not JSON-serialisable ({exc}); use numbers, strings, lists, arrays") from exc
    return target


def _imwrite(path: Path, image: np.ndarray) -> None:
    if not cv2().imwrite(str(path), image):
        raise InputError(f"OpenCV could not write {path}")


# ------------------------------------------------------------------ reader
def sample_complete(root: str | Path, sample_id: str) -> bool:
    """True when ``root/<sample_id>/`` holds every file of a sample (cheap: no decoding)."""
    folder = Path(root) / sample_id
    return folder.is_dir() and all((folder / f).is_file() for f in SAMPLE_FILES)


def list_samples(root: str | Path) -> list[str]:
    """Sorted ids of the sample folders under ``root`` (folders holding a ``meta.json``; hidden ones skipped)."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"synthetic dataset folder not found: {root}\nexpected layout:\n{SYNTH_LAYOUT}")
    return sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")
                  and (p / "meta.json").is_file())


def _corrupt(folder: Path, problem: str) -> InputError:
    return InputError(
        f"sample folder {folder} is incomplete or corrupted: {problem}; delete the folder and run synth again "
        f"(finished samples are skipped)\nexpected layout:\n{SYNTH_LAYOUT}"
    )


def _read_meta(folder: Path) -> dict[str, Any]:
    path = folder / "meta.json"
    if not path.is_file():
        raise _corrupt(folder, "meta.json is missing")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise _corrupt(folder, f"meta.json is not valid JSON ({exc})") from exc
    for key in ("intrinsics", "depth_scale"):
        if key not in meta:
            raise _corrupt(folder, f"meta.json has no {key!r}")
    return meta


def _read_uint16(folder: Path, name: str, channels: int) -> np.ndarray:
    path = folder / name
    if not path.is_file():
        raise _corrupt(folder, f"{name} is missing")
    img = cv2().imread(str(path), cv2().IMREAD_UNCHANGED)
    if img is None:
        raise _corrupt(folder, f"{name} cannot be decoded")
    want_ndim = 2 if channels == 1 else 3
    if img.dtype != np.uint16 or img.ndim != want_ndim or (channels > 1 and img.shape[2] != channels):
        raise _corrupt(folder, f"{name} must be {channels}-channel 16-bit, got {img.dtype} {img.shape}")
    return img


def read_sample(root: str | Path, sample_id: str, categories: Sequence[str] = SYNTH_CATEGORIES) -> Sample:
    """Decode ``root/<sample_id>/`` into a :class:`Sample` (masks from ``instances.png``).

    Raises:
        InputError: a missing, undecodable or inconsistent file (the message names it and the fix).
    """
    folder = Path(root) / sample_id
    if not folder.is_dir():
        raise InputError(f"sample folder not found: {folder}\nexpected layout:\n{SYNTH_LAYOUT}")
    meta = _read_meta(folder)
    for name in SAMPLE_FILES:
        if not (folder / name).is_file():
            raise _corrupt(folder, f"{name} is missing")
    try:
        rgb = read_rgb(folder / "rgb.png")
        scale = float(meta["depth_scale"])
        depth_raw = read_depth_png(folder / "depth_raw.png", scale)
        depth_gt = read_depth_png(folder / "depth_gt.png", scale)
        intr = CameraIntrinsics(**{k: meta["intrinsics"][k] for k in _INTRINSICS_KEYS})
    except (InputError, KeyError, TypeError) as exc:
        raise _corrupt(folder, str(exc)) from exc
    normals = decode_normals(_read_uint16(folder, "normals_gt.png", 3)[..., ::-1])
    id_image = _read_uint16(folder, "instances.png", 1)
    shapes = {"rgb.png": rgb.shape[:2], "depth_raw.png": depth_raw.shape, "depth_gt.png": depth_gt.shape,
              "normals_gt.png": normals.shape[:2], "instances.png": id_image.shape, "intrinsics": intr.shape}
    if len(set(shapes.values())) != 1:
        raise _corrupt(folder, f"image sizes disagree: {shapes}")
    objects = {int(o["id"]): o for o in meta.get("objects", [])}
    masks, ids = instances_from_id_image(id_image)
    unknown = [int(i) for i in ids if int(i) not in objects]
    if unknown:
        raise _corrupt(folder, f"instances.png has ids {unknown} missing from meta.json objects")
    names = [category_of(objects[int(i)], categories) for i in ids]
    return Sample(
        sample_id=sample_id,
        rgb=rgb,
        depth_raw_m=depth_raw,
        depth_gt_m=depth_gt,
        normals_gt=normals,
        intrinsics=intr,
        masks=masks,
        labels=np.asarray([categories.index(n) + 1 for n in names], dtype=np.int64),
        object_ids=ids,
        label_names=tuple(names),
        transparent=np.asarray([bool(objects[int(i)].get("transparent", True)) for i in ids], dtype=bool),
        meta=meta,
    )


def check_sample(root: str | Path, sample_id: str) -> None:
    """Fully decode one sample folder; raises :class:`InputError` naming the broken file."""
    read_sample(root, sample_id)


# ------------------------------------------------------------ annotations
def coco_categories(categories: Sequence[str] = SYNTH_CATEGORIES) -> list[dict[str, Any]]:
    return [{"id": i + 1, "name": name, "supercategory": "distractor" if name == "distractor" else "vessel"}
            for i, name in enumerate(categories)]


def build_coco(
    root: str | Path, sample_ids: Sequence[str] | None = None, categories: Sequence[str] = SYNTH_CATEGORIES
) -> dict[str, Any]:
    """COCO instances for the sample folders under ``root`` (all, sorted, unless ``sample_ids`` is given).

    Image ids are 1-based in sample order; annotation ids count up over images in object-id order.
    Only ``instances.png`` and ``meta.json`` are read.
    """
    root = Path(root)
    ids = list(sample_ids) if sample_ids is not None else list_samples(root)
    if not ids:
        raise InputError(f"no sample folders under {root}; nothing to annotate\nexpected layout:\n{SYNTH_LAYOUT}")
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    from pycocotools import mask as mask_utils

    for image_id, sid in enumerate(ids, start=1):
        folder = root / sid
        if not folder.is_dir():
            raise InputError(f"sample folder not found: {folder}")
        meta = _read_meta(folder)
        id_image = _read_uint16(folder, "instances.png", 1)
        H, W = id_image.shape
        images.append({"id": image_id, "file_name": f"{sid}/rgb.png", "width": W, "height": H, "sample_id": sid})
        objects = {int(o["id"]): o for o in meta.get("objects", [])}
        masks, present = instances_from_id_image(id_image)
        for mask, oid in zip(masks, present):
            if int(oid) not in objects:
                raise _corrupt(folder, f"instances.png has id {int(oid)} missing from meta.json objects")
            obj = objects[int(oid)]
            rle = mask_to_rle(mask)
            bbox = mask_utils.toBbox(rle).tolist()
            annotations.append({
                "id": len(annotations) + 1,
                "image_id": image_id,
                "category_id": list(categories).index(category_of(obj, categories)) + 1,
                "segmentation": rle,
                "area": float(mask_utils.area(rle)),
                "bbox": [float(v) for v in bbox],
                "iscrowd": 0,
                "object_id": int(oid),
                "transparent": bool(obj.get("transparent", True)),
            })
    return {
        "info": {"description": "TransGrasp synthetic transparent labware", "format": FORMAT_NAME,
                 "version": FORMAT_VERSION},
        "images": images,
        "annotations": annotations,
        "categories": coco_categories(categories),
    }


def write_annotations(root: str | Path, coco: Mapping[str, Any]) -> Path:
    """Write ``root/annotations.json`` atomically."""
    path = Path(root) / "annotations.json"
    atomic_write_text(path, json.dumps(dict(coco), separators=(",", ":")) + "\n")  # compact: RLE-heavy
    return path


def merge_annotations(annotation_files: Sequence[str | Path], out_root: str | Path) -> dict[str, Any]:
    """Merge several ``annotations.json`` (e.g. shards in separate folders) into ``out_root/annotations.json``.

    File names are rewritten relative to ``out_root``; image and annotation ids are renumbered in
    input order; categories must agree; a sample id appearing twice is an error. Shards that wrote
    into one folder need no merge: ``write_annotations(root, build_coco(root))``.
    """
    if not annotation_files:
        raise InputError("merge_annotations needs at least one annotations.json")
    out_root = Path(out_root)
    if not out_root.is_dir():
        raise InputError(f"output folder not found: {out_root}")
    merged: dict[str, Any] = {"info": {}, "images": [], "annotations": [], "categories": None}
    seen: dict[str, Path] = {}
    for f in annotation_files:
        f = Path(f)
        data = load_coco_json(f)
        if merged["categories"] is None:
            merged["categories"] = data["categories"]
            merged["info"] = data.get("info", {})
        elif data["categories"] != merged["categories"]:
            raise InputError(f"{f}: categories differ from {annotation_files[0]}; only shards of one format merge")
        rel = Path(os.path.relpath(f.parent.resolve(), out_root.resolve()))
        id_map: dict[int, int] = {}
        for im in data["images"]:
            new = dict(im)
            new["id"] = len(merged["images"]) + 1
            new["file_name"] = (rel / im["file_name"]).as_posix() if str(rel) != "." else im["file_name"]
            key = new["file_name"]
            if key in seen:
                raise InputError(f"sample {key} appears in both {seen[key]} and {f}; shards must not overlap")
            seen[key] = f
            id_map[int(im["id"])] = new["id"]
            merged["images"].append(new)
        for ann in data["annotations"]:
            new = dict(ann)
            new["id"] = len(merged["annotations"]) + 1
            new["image_id"] = id_map[int(ann["image_id"])]
            merged["annotations"].append(new)
    write_annotations(out_root, merged)
    return merged


class SynthDataset:
    """Reader of our synthetic format; ``annotations.json`` is the index, masks come from its RLE.

    Args:
        root: the dataset folder.
        annotation_file: defaults to ``root/annotations.json``.
        from_folders: ignore ``annotations.json`` and index the sample folders directly
            (masks from ``instances.png``), e.g. before shards are merged.
    """

    def __init__(self, root: str | Path, annotation_file: str | Path | None = None, from_folders: bool = False):
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError(f"synthetic dataset folder not found: {self.root}\nexpected layout:\n{SYNTH_LAYOUT}")
        if from_folders:
            self.data = build_coco(self.root)
        else:
            ann = Path(annotation_file) if annotation_file is not None else self.root / "annotations.json"
            if not ann.is_file():
                raise InputError(
                    f"{ann} not found: merge the shards first (`transgrasp synth --merge`, or "
                    f"transgrasp.datasets.synthetic.write_annotations(root, build_coco(root))), "
                    f"or open with from_folders=True\nexpected layout:\n{SYNTH_LAYOUT}"
                )
            self.data = load_coco_json(ann)
        self._names = tuple(c["name"] for c in sorted(self.data["categories"], key=lambda c: c["id"]))
        self._categories = {int(c["id"]): str(c["name"]) for c in self.data["categories"]}
        self._images = sorted(self.data["images"], key=lambda im: int(im["id"]))
        self._anns: dict[int, list[dict[str, Any]]] = {int(im["id"]): [] for im in self._images}
        for a in self.data["annotations"]:
            if int(a["image_id"]) not in self._anns:
                raise InputError(f"annotation {a.get('id')} refers to unknown image {a['image_id']}")
            self._anns[int(a["image_id"])].append(a)
        self._ids = [str(im.get("sample_id", Path(im["file_name"]).parent.as_posix())) for im in self._images]

    @property
    def ids(self) -> list[str]:
        return list(self._ids)

    @property
    def categories(self) -> dict[int, str]:
        return dict(self._categories)

    def __len__(self) -> int:
        return len(self._images)

    def __getitem__(self, index: int) -> Sample:
        i = check_index(index, len(self), "SynthDataset")
        image = self._images[i]
        folder_rel = Path(image["file_name"]).parent
        if not folder_rel.parts:
            raise InputError(f"image {image['id']}: file_name {image['file_name']!r} is not '<sample_id>/rgb.png'")
        base = read_sample(self.root, folder_rel.as_posix(), categories=self._names)
        anns = self._anns[int(image["id"])]
        H, W = base.image_size
        masks = np.zeros((len(anns), H, W), dtype=bool)
        for k, a in enumerate(anns):
            masks[k] = rle_to_mask(a["segmentation"])
        labels = np.asarray([int(a["category_id"]) for a in anns], dtype=np.int64)
        return Sample(
            sample_id=self._ids[i],
            rgb=base.rgb,
            depth_raw_m=base.depth_raw_m,
            depth_gt_m=base.depth_gt_m,
            normals_gt=base.normals_gt,
            intrinsics=base.intrinsics,
            masks=masks,
            labels=labels,
            object_ids=np.asarray([int(a.get("object_id", a["id"])) for a in anns], dtype=np.int64),
            label_names=tuple(self._categories[int(c)] for c in labels),
            transparent=np.asarray([bool(a.get("transparent", True)) for a in anns], dtype=bool),
            iscrowd=np.asarray([bool(a.get("iscrowd", 0)) for a in anns], dtype=bool),
            meta=base.meta,
        )
