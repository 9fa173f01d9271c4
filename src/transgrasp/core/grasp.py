"""Parallel-jaw grasps in the GraspNet-1Billion ``(N, 17)`` layout.

Convention
----------
Each row is ``[score, width, height, depth, R (9, row-major), t (3), object_id]``
exactly as graspnetAPI stores it, so ``.npy`` files interoperate both ways.
The rotation's columns are (approach, closing/width axis, height axis). The
translation ``t`` is the centre between the fingers; the fingertips reach
``+depth`` along the approach from it. Width, height and depth are metres.
Unlike graspnetAPI, a :class:`GraspGroup` knows which frame it is in.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.transform import RigidTransform, check_rotation

__all__ = ["GRASP_ARRAY_LEN", "Grasp", "GraspGroup", "rotation_angle_between"]

GRASP_ARRAY_LEN = 17
# Column layout, kept in this module only (no magic offsets elsewhere).
_SCORE, _WIDTH, _HEIGHT, _DEPTH = 0, 1, 2, 3
_ROT = slice(4, 13)
_TRANS = slice(13, 16)
_OBJ = 16


def rotation_angle_between(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Geodesic angle (radians) between rotations, broadcast over leading dims of (..., 3, 3)."""
    rel = np.einsum("...ji,...jk->...ik", Ra, Rb)
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


@dataclass(frozen=True)
class Grasp:
    """One grasp: a read-only view of a 17-vector plus its frame."""

    array: np.ndarray
    frame: str = "cam"

    def __post_init__(self) -> None:
        arr = np.asarray(self.array, dtype=np.float64).reshape(-1)
        if arr.shape != (GRASP_ARRAY_LEN,):
            raise InputError(f"a grasp is a {GRASP_ARRAY_LEN}-vector, got shape {np.shape(self.array)}")
        arr = arr.copy()
        arr.setflags(write=False)
        object.__setattr__(self, "array", arr)

    @classmethod
    def from_pose(
        cls,
        rotation: np.ndarray,
        translation: np.ndarray,
        *,
        width_m: float,
        score: float = 0.0,
        height_m: float = 0.02,
        depth_m: float = 0.02,
        object_id: int = -1,
        frame: str = "cam",
    ) -> Grasp:
        R = check_rotation(rotation, "grasp rotation")
        arr = np.zeros(GRASP_ARRAY_LEN)
        arr[_SCORE], arr[_WIDTH], arr[_HEIGHT], arr[_DEPTH] = score, width_m, height_m, depth_m
        arr[_ROT] = R.reshape(-1)
        arr[_TRANS] = np.asarray(translation, dtype=np.float64).reshape(3)
        arr[_OBJ] = object_id
        return cls(arr, frame)

    score = property(lambda self: float(self.array[_SCORE]))
    width = property(lambda self: float(self.array[_WIDTH]))
    height = property(lambda self: float(self.array[_HEIGHT]))
    depth = property(lambda self: float(self.array[_DEPTH]))
    rotation = property(lambda self: self.array[_ROT].reshape(3, 3))
    translation = property(lambda self: self.array[_TRANS])
    object_id = property(lambda self: int(self.array[_OBJ]))

    @property
    def approach(self) -> np.ndarray:
        """Unit approach direction (rotation column 0)."""
        return self.rotation[:, 0]

    @property
    def closing_axis(self) -> np.ndarray:
        """Unit direction the fingers close along (rotation column 1)."""
        return self.rotation[:, 1]

    def pose(self, grasp_frame: str = "grasp") -> RigidTransform:
        """``T_<frame>_grasp``: the gripper frame (x approach, y closing) in ``self.frame``."""
        return RigidTransform(self.rotation, self.translation, from_frame=grasp_frame, to_frame=self.frame)


class GraspGroup:
    """A batch of grasps over one ``(N, 17)`` float64 array, in one frame.

    Accessors return views or copies by name (``scores``, ``widths``, ``rotations``
    (N, 3, 3), ``translations`` (N, 3), ``object_ids``); no caller needs the offsets.
    """

    def __init__(self, array: np.ndarray | None = None, frame: str = "cam") -> None:
        if array is None:
            array = np.zeros((0, GRASP_ARRAY_LEN))
        arr = np.asarray(array, dtype=np.float64)
        if arr.ndim == 1 and arr.shape == (GRASP_ARRAY_LEN,):
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != GRASP_ARRAY_LEN:
            raise InputError(
                f"GraspGroup needs an (N, {GRASP_ARRAY_LEN}) array in the graspnetAPI layout, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            bad = np.unique(np.nonzero(~np.isfinite(arr))[0])
            raise InputError(f"GraspGroup rows {bad[:10].tolist()} contain NaN or inf")
        self.array = arr
        self.frame = frame

    # -------------------------------------------------------------- builders
    @classmethod
    def from_poses(
        cls,
        rotations: np.ndarray,
        translations: np.ndarray,
        *,
        widths_m: np.ndarray,
        scores: np.ndarray | None = None,
        heights_m: np.ndarray | float = 0.02,
        depths_m: np.ndarray | float = 0.02,
        object_ids: np.ndarray | int = -1,
        frame: str = "cam",
        check: bool = True,
    ) -> GraspGroup:
        """Build from (N, 3, 3) rotations and (N, 3) translations (metres)."""
        R = np.asarray(rotations, dtype=np.float64)
        t = np.asarray(translations, dtype=np.float64)
        if R.ndim != 3 or R.shape[1:] != (3, 3):
            raise InputError(f"rotations must be (N, 3, 3), got {R.shape}")
        n = R.shape[0]
        if t.shape != (n, 3):
            raise InputError(f"translations must be ({n}, 3) to match rotations, got {t.shape}")
        if check and n:
            err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
            bad = np.nonzero(err > 1e-5)[0]
            if bad.size:
                raise InputError(f"grasp rotations {bad[:10].tolist()} are not orthonormal (max error {err.max():.2e})")
        arr = np.zeros((n, GRASP_ARRAY_LEN))
        arr[:, _SCORE] = 0.0 if scores is None else np.broadcast_to(scores, n)
        arr[:, _WIDTH] = np.broadcast_to(widths_m, n)
        arr[:, _HEIGHT] = np.broadcast_to(heights_m, n)
        arr[:, _DEPTH] = np.broadcast_to(depths_m, n)
        arr[:, _ROT] = R.reshape(n, 9)
        arr[:, _TRANS] = t
        arr[:, _OBJ] = np.broadcast_to(object_ids, n)
        return cls(arr, frame)

    @classmethod
    def from_npy(cls, path: str | Path, frame: str = "cam") -> GraspGroup:
        """Load a graspnetAPI ``.npy`` (an (N, 17) float array; no pickles)."""
        from transgrasp.core.io import load_npy

        arr = load_npy(path, "grasp")
        try:
            return cls(arr, frame)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from exc

    def save_npy(self, path: str | Path) -> None:
        """Write the (N, 17) array as graspnetAPI does (float64 unless the source was float32)."""
        from transgrasp.core.io import atomic_save_npy

        atomic_save_npy(path, self.array)

    # ------------------------------------------------------------- accessors
    def __len__(self) -> int:
        return int(self.array.shape[0])

    def __iter__(self) -> Iterator[Grasp]:
        for row in self.array:
            yield Grasp(row, self.frame)

    def __getitem__(self, index: int | slice | np.ndarray | list[int]) -> Grasp | GraspGroup:
        if isinstance(index, (int, np.integer)):
            return Grasp(self.array[index], self.frame)
        return GraspGroup(self.array[index], self.frame)

    @property
    def scores(self) -> np.ndarray:
        return self.array[:, _SCORE]

    @scores.setter
    def scores(self, value: np.ndarray) -> None:
        self.array[:, _SCORE] = value

    @property
    def widths(self) -> np.ndarray:
        return self.array[:, _WIDTH]

    @property
    def heights(self) -> np.ndarray:
        return self.array[:, _HEIGHT]

    @property
    def depths(self) -> np.ndarray:
        return self.array[:, _DEPTH]

    @property
    def rotations(self) -> np.ndarray:
        """(N, 3, 3) rotation matrices (a copy)."""
        return self.array[:, _ROT].reshape(-1, 3, 3).copy()

    @property
    def translations(self) -> np.ndarray:
        """(N, 3) grasp centres, metres (a view)."""
        return self.array[:, _TRANS]

    @property
    def approaches(self) -> np.ndarray:
        """(N, 3) unit approach vectors."""
        return self.rotations[:, :, 0]

    @property
    def closing_axes(self) -> np.ndarray:
        """(N, 3) unit closing directions."""
        return self.rotations[:, :, 1]

    @property
    def object_ids(self) -> np.ndarray:
        return self.array[:, _OBJ].astype(np.int64)

    @object_ids.setter
    def object_ids(self, value: np.ndarray) -> None:
        self.array[:, _OBJ] = value

    # ------------------------------------------------------------ operations
    def copy(self) -> GraspGroup:
        return GraspGroup(self.array.copy(), self.frame)

    def sort_by_score(self, descending: bool = True) -> GraspGroup:
        """A new group ordered by score (stable, so ties keep their order)."""
        order = np.argsort(-self.scores if descending else self.scores, kind="stable")
        return GraspGroup(self.array[order], self.frame)

    def transformed(self, T: RigidTransform) -> GraspGroup:
        """Express the grasps in ``T.to_frame``; ``T.from_frame`` must be this group's frame."""
        if T.from_frame != self.frame:
            raise FrameMismatchError(f"{T.name} maps from {T.from_frame!r} but these grasps are in {self.frame!r}")
        out = self.array.copy()
        R = self.rotations
        out[:, _ROT] = np.einsum("ij,njk->nik", T.rotation, R).reshape(-1, 9)
        out[:, _TRANS] = T.apply(self.translations)
        return GraspGroup(out, T.to_frame)

    def nms(self, translation_thresh_m: float = 0.03, rotation_thresh_rad: float = np.deg2rad(30.0)) -> GraspGroup:
        """Greedy non-maximum suppression, as graspnetAPI's ``GraspGroup.nms``.

        A grasp is dropped when a higher-scored kept grasp lies within both
        ``translation_thresh_m`` of it and ``rotation_thresh_rad`` of its rotation.
        Written here rather than taking graspnetAPI's compiled ``grasp_nms``
        extension, which would be a dependency for ~20 lines; vectorised per kept row.
        Returns the kept grasps, highest score first.
        """
        if len(self) == 0:
            return self.copy()
        ordered = self.sort_by_score()
        t = ordered.translations
        R = ordered.rotations
        alive = np.ones(len(ordered), dtype=bool)
        keep: list[int] = []
        for i in range(len(ordered)):
            if not alive[i]:
                continue
            keep.append(i)
            rest = np.nonzero(alive)[0]
            rest = rest[rest > i]
            if rest.size == 0:
                break
            close_t = np.linalg.norm(t[rest] - t[i], axis=1) < translation_thresh_m
            cand = rest[close_t]
            if cand.size:
                close_r = rotation_angle_between(R[i][None], R[cand]) < rotation_thresh_rad
                alive[cand[close_r]] = False
        return GraspGroup(ordered.array[keep], self.frame)

    def __repr__(self) -> str:
        return f"GraspGroup(n={len(self)}, frame={self.frame!r})"
