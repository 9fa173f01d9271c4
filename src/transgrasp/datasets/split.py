"""Train/val splits by a seeded hash of the sample id, subsets, and plain iteration (no torch).

A sample's side depends only on ``(seed, sample_id)``: adding samples to a dataset never
moves an existing sample to the other side, and shards split exactly as the whole.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Sequence

from transgrasp.core.errors import InputError
from transgrasp.datasets.sample import Dataset, Sample, check_index

__all__ = ["Subset", "hash_fraction", "iterate", "split_dataset", "split_ids"]


def hash_fraction(sample_id: str, seed: int = 0) -> float:
    """A number in [0, 1) fixed by ``(seed, sample_id)`` (SHA-256, so the same on every machine)."""
    digest = hashlib.sha256(f"{int(seed)}:{sample_id}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


def split_ids(ids: Sequence[str], val_fraction: float = 0.2, seed: int = 0) -> tuple[list[str], list[str]]:
    """``(train_ids, val_ids)``: an id goes to val when ``hash_fraction(id, seed) < val_fraction``; order kept."""
    if not 0.0 <= val_fraction <= 1.0:
        raise InputError(f"val_fraction must lie in [0, 1], got {val_fraction}")
    if len(set(ids)) != len(ids):
        raise InputError("sample ids must be unique to split by id")
    train: list[str] = []
    val: list[str] = []
    for sid in ids:
        (val if hash_fraction(sid, seed) < val_fraction else train).append(sid)
    return train, val


class Subset:
    """The samples of ``dataset`` whose ids are in ``ids`` (in ``ids`` order); a :class:`Dataset` itself."""

    def __init__(self, dataset: Dataset, ids: Sequence[str]) -> None:
        index = {sid: i for i, sid in enumerate(dataset.ids)}
        missing = [sid for sid in ids if sid not in index]
        if missing:
            raise InputError(f"{len(missing)} ids are not in the dataset, e.g. {missing[:3]}")
        self.dataset = dataset
        self._ids = list(ids)
        self._index = [index[sid] for sid in self._ids]

    @property
    def ids(self) -> list[str]:
        return list(self._ids)

    @property
    def categories(self) -> dict[int, str]:
        return self.dataset.categories

    def __len__(self) -> int:
        return len(self._ids)

    def __getitem__(self, index: int) -> Sample:
        return self.dataset[self._index[check_index(index, len(self), "Subset")]]


def split_dataset(dataset: Dataset, val_fraction: float = 0.2, seed: int = 0) -> tuple[Subset, Subset]:
    """``(train, val)`` subsets by :func:`split_ids`."""
    train, val = split_ids(dataset.ids, val_fraction, seed)
    return Subset(dataset, train), Subset(dataset, val)


def iterate(dataset: Dataset, ids: Sequence[str] | None = None) -> Iterator[Sample]:
    """Samples in dataset order, or in the order of ``ids``."""
    if ids is None:
        for i in range(len(dataset)):
            yield dataset[i]
    else:
        subset = Subset(dataset, ids)
        for i in range(len(subset)):
            yield subset[i]
