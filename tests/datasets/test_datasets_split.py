"""Seeded hash splits: stable, growth-proof, roughly the asked fraction; Subset and iterate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.datasets import Subset, iterate, split_dataset, split_ids
from transgrasp.datasets.split import hash_fraction
from transgrasp.datasets.synthetic import SynthDataset, build_coco, write_annotations, write_sample


def test_split_is_stable_and_growth_proof() -> None:
    ids = [f"{k:06d}" for k in range(2000)]
    train, val = split_ids(ids, val_fraction=0.2, seed=7)
    assert sorted(train + val) == ids and not set(train) & set(val)
    assert 0.17 < len(val) / len(ids) < 0.23
    # a larger dataset keeps every old id on its side
    train2, val2 = split_ids(ids + [f"{k:06d}" for k in range(2000, 2500)], 0.2, seed=7)
    assert set(val) <= set(val2) and set(train) <= set(train2)
    # a different seed gives a different split; the same seed the same one
    assert split_ids(ids, 0.2, seed=8)[1] != val
    assert split_ids(ids, 0.2, seed=7)[1] == val
    # the documented definition: SHA-256 of "seed:id", first 8 bytes
    import hashlib

    u = int.from_bytes(hashlib.sha256(b"7:000123").digest()[:8], "big") / 2**64
    assert hash_fraction("000123", 7) == u
    assert ("000123" in val) == (u < 0.2)


def test_split_bad_input() -> None:
    with pytest.raises(InputError, match="val_fraction"):
        split_ids(["a"], 1.5)
    with pytest.raises(InputError, match="unique"):
        split_ids(["a", "a"], 0.5)


def test_subset_and_iterate(tmp_path: Path) -> None:
    H, W = 24, 32
    for k in range(4):
        ids = np.zeros((H, W), np.uint16)
        ids[2:6, 2:6] = 1
        write_sample(tmp_path, f"s{k}", rgb=np.full((H, W, 3), k, np.uint8),
                     depth_raw_m=np.full((H, W), 0.5, np.float32), depth_gt_m=np.full((H, W), 0.5, np.float32),
                     normals_gt=np.full((H, W, 3), np.nan, np.float32), instance_ids=ids,
                     meta={"intrinsics": {"fx": 30, "fy": 30, "cx": 15.5, "cy": 11.5, "width": W, "height": H},
                           "objects": [{"id": 1, "type": "beaker", "transparent": True}]})
    write_annotations(tmp_path, build_coco(tmp_path))
    ds = SynthDataset(tmp_path)
    train, val = split_dataset(ds, 0.5, seed=1)
    assert sorted(train.ids + val.ids) == ds.ids
    sub = Subset(ds, ["s3", "s1"])
    assert [int(s.rgb[0, 0, 0]) for s in iterate(sub)] == [3, 1]
    assert [s.sample_id for s in iterate(ds, ["s2"])] == ["s2"]
    assert sub.categories == ds.categories
    with pytest.raises(InputError, match="not in the dataset"):
        Subset(ds, ["nope"])
    with pytest.raises(IndexError):
        sub[2]
