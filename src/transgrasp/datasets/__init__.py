"""Dataset readers (our synthetic format, COCO, Trans10K, ClearGrasp, TransCG, GraspNet-1Billion).

Every reader returns :class:`Sample` objects in SI units (depth in metres, 0 = missing)
and follows the :class:`Dataset` protocol (``len``, indexing, ``ids``, ``categories``).
:func:`open_dataset` picks the reader from a folder's layout.
"""

from __future__ import annotations

from pathlib import Path

from transgrasp.core.errors import InputError
from transgrasp.datasets.cleargrasp import ClearGraspRealDataset, ClearGraspSyntheticDataset
from transgrasp.datasets.coco import CocoDataset
from transgrasp.datasets.graspnet import GraspNetDataset
from transgrasp.datasets.sample import Dataset, Sample, boxes_from_masks, edge_map_from_masks, instances_from_masks
from transgrasp.datasets.split import Subset, iterate, split_dataset, split_ids
from transgrasp.datasets.synthetic import SYNTH_CATEGORIES, SynthDataset
from transgrasp.datasets.trans10k import Trans10KDataset
from transgrasp.datasets.transcg import TransCGDataset

__all__ = [
    "DATASET_KINDS",
    "SYNTH_CATEGORIES",
    "ClearGraspRealDataset",
    "ClearGraspSyntheticDataset",
    "CocoDataset",
    "Dataset",
    "GraspNetDataset",
    "Sample",
    "Subset",
    "SynthDataset",
    "Trans10KDataset",
    "TransCGDataset",
    "boxes_from_masks",
    "detect_kind",
    "edge_map_from_masks",
    "instances_from_masks",
    "iterate",
    "open_dataset",
    "split_dataset",
    "split_ids",
]

DATASET_KINDS = ("synth", "coco", "trans10k", "cleargrasp-real", "cleargrasp-synthetic", "transcg", "graspnet")


def detect_kind(path: str | Path) -> str:
    """The dataset kind of ``path`` from its layout (one of :data:`DATASET_KINDS`)."""
    path = Path(path)
    if path.is_file() and path.suffix == ".json":
        return "coco"
    if not path.is_dir():
        raise InputError(f"dataset path not found: {path}")
    if (path / "annotations.json").is_file() and (any(path.glob("*/meta.json")) or any(path.glob("*/*/meta.json"))):
        return "synth"  # merged shards keep their samples one folder deeper
    if (path / "metadata.json").is_file() and (path / "camera_intrinsics").is_dir():
        return "transcg"
    if (path / "scenes").is_dir():
        return "graspnet"
    if (path / "train" / "images").is_dir() or (path / "validation").is_dir():
        return "trans10k"
    if (path / "camera_intrinsics.yaml").is_file() or any(path.glob("*/camera_intrinsics.yaml")) or any(
        path.glob("*/*/camera_intrinsics.yaml")
    ):
        return "cleargrasp-real"
    if (path / "rgb-imgs").is_dir() or any(path.glob("*/rgb-imgs")) or any(path.glob("*/*/rgb-imgs")):
        return "cleargrasp-synthetic"
    if any(p.is_dir() and (p / "meta.json").is_file() for p in path.iterdir()):
        return "synth"
    raise InputError(
        f"cannot tell which dataset {path} is; give kind= one of {', '.join(DATASET_KINDS)} "
        "(synth: annotations.json + <id>/meta.json; transcg: metadata.json + camera_intrinsics/; "
        "graspnet: scenes/; trans10k: train/images/; cleargrasp-real: camera_intrinsics.yaml; "
        "cleargrasp-synthetic: rgb-imgs/; coco: a .json file)"
    )


def open_dataset(path: str | Path, kind: str | None = None, **kwargs: object) -> Dataset:
    """Open a dataset folder (or COCO json) with the reader for its layout; ``kwargs`` go to the reader."""
    kind = kind or detect_kind(path)
    readers: dict[str, type] = {
        "synth": SynthDataset,
        "coco": CocoDataset,
        "trans10k": Trans10KDataset,
        "cleargrasp-real": ClearGraspRealDataset,
        "cleargrasp-synthetic": ClearGraspSyntheticDataset,
        "transcg": TransCGDataset,
        "graspnet": GraspNetDataset,
    }
    if kind not in readers:
        raise InputError(f"unknown dataset kind {kind!r}; use one of {', '.join(DATASET_KINDS)}")
    if kind == "synth" and not (Path(path) / "annotations.json").is_file():
        kwargs.setdefault("from_folders", True)
    return readers[kind](path, **kwargs)  # type: ignore[no-any-return]
