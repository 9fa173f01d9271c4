"""Tracebot real captures (RealSense D435, transparent lab containers on a bench) with rendered truth.

Layout (GitHub ``negarl/Transparent-Object-Pose-Refinement``, folder ``dataset/``)::

    ROOT/camera_d435.yaml              image_width, image_height, camera_matrix (9 numbers, row-major)
    ROOT/groundtruth_handeye.txt       per line ``id tx ty tz qx qy qz qw``: T_world_cam of frame ``id``
                                       (quaternion scalar-last; the world's z axis points down, to the bench)
    ROOT/objects/objects.yaml          [{id, name, mesh, scale?}]: meshes (.ply, already in metres)
    ROOT/scenes/NNN/associations.txt   ``id depth/<id>.png id rgb/<id>.png`` per frame
    ROOT/scenes/NNN/poses.yaml         [{id, pose: 16 numbers row-major}]: T_world_obj, static per scene
    ROOT/scenes/NNN/rgb/, depth/       colour PNG, depth PNG uint16 millimetres aligned to colour
    ROOT/scenes/NNN/masks/<name>_<k>_<id>.png   modal mask of instance k of the object, 0/255

Truth: ``T_cam_obj = inv(T_world_cam) @ T_world_obj``. Depth truth is a z-buffer of the meshes at their
poses (:func:`render_depth`, planar z, our integer pixel centres); the bench has no mesh, so the truth is
defined inside the rendered silhouettes only. The given masks were rendered with OpenGL pixel centres
(+0.5 px): :meth:`TracebotDataset.render` with ``pixel_centre=0.5`` reproduces them. The symmetry axis,
radius and height come from each mesh itself (:func:`revolution_axis`); the bench plane is the world plane
``z = max z`` of the posed meshes (the objects stand on it and the world's z points down).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import RGBDFrame
from transgrasp.core.io import cv2, read_depth_png, read_rgb
from transgrasp.core.transform import RigidTransform
from transgrasp.datasets.real_sample import ObjectTruth, RealSample
from transgrasp.datasets.sample import require_dir, require_file
from transgrasp.geometry import TablePlane

__all__ = ["TRACEBOT_SOURCE", "RevolutionAxis", "TracebotDataset", "render_depth", "revolution_axis"]

TRACEBOT_SOURCE = ("Tracebot lab containers, RealSense D435: GitHub negarl/Transparent-Object-Pose-Refinement, "
                   "folder dataset/")
TRACEBOT_LAYOUT = """  ROOT/camera_d435.yaml, ROOT/groundtruth_handeye.txt (id tx ty tz qx qy qz qw, camera->world)
  ROOT/objects/objects.yaml (+ the .ply meshes it names, metres)
  ROOT/scenes/NNN/{rgb,depth,masks}/, associations.txt, poses.yaml (object->world, 16 numbers row-major)"""
WORLD_UP = np.array([0.0, 0.0, -1.0])
"""The world's "up" (the Tracebot world's z axis points down, toward the bench)."""
_ORTHO_REPAIR_TOL = 1e-4  # poses.yaml rotations are float32-printed: re-orthonormalise rounding, reject worse


# ---------------------------------------------------------------- rendering
def render_depth(
    meshes: list[tuple[np.ndarray, np.ndarray]],
    intrinsics: CameraIntrinsics,
    pixel_centre: float = 0.0,
    near_m: float = 1e-3,
    max_candidates: int = 4_000_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Z-buffer of triangle meshes already posed in the camera frame.

    Each triangle is tested at the pixel centres inside its projected bounding box (vectorised; the
    depth is perspective-correct, ``1/z`` interpolated with screen-space barycentrics, so it is planar z).

    Args:
        meshes: ``[(vertices_cam (V, 3) metres, faces (F, 3) int)]``.
        intrinsics: the image's pinhole intrinsics.
        pixel_centre: where pixel ``i``'s centre sits in continuous image coordinates: 0 = ours (integer
            centres), 0.5 = OpenGL's (``i + 0.5``).
        near_m: triangles with a vertex closer than this (or behind the camera) are skipped.
        max_candidates: (triangle, pixel) tests per batch (bounds the memory).

    Returns:
        ``(depth (H, W) float32 metres, 0 = no surface; ids (H, W) int32 index of the nearest mesh, -1 = none)``.
    """
    H, W = intrinsics.height, intrinsics.width
    pix: list[np.ndarray] = []
    zs: list[np.ndarray] = []
    ids: list[np.ndarray] = []
    for k, (verts, faces) in enumerate(meshes):
        v = np.asarray(verts, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        zt = v[f, 2]
        f = f[(zt > near_m).all(axis=1)]
        if not len(f):
            continue
        z = np.where(v[:, 2] > near_m, v[:, 2], 1.0)
        U = (intrinsics.fx * v[:, 0] / z + intrinsics.cx - pixel_centre)[f]
        V = (intrinsics.fy * v[:, 1] / z + intrinsics.cy - pixel_centre)[f]
        iz = 1.0 / v[f, 2]
        u0 = np.clip(np.ceil(U.min(axis=1)), 0, W).astype(np.int64)
        u1 = np.clip(np.floor(U.max(axis=1)), -1, W - 1).astype(np.int64)
        v0 = np.clip(np.ceil(V.min(axis=1)), 0, H).astype(np.int64)
        v1 = np.clip(np.floor(V.max(axis=1)), -1, H - 1).astype(np.int64)
        nx, ny = u1 - u0 + 1, v1 - v0 + 1
        area = (U[:, 1] - U[:, 0]) * (V[:, 2] - V[:, 0]) - (U[:, 2] - U[:, 0]) * (V[:, 1] - V[:, 0])
        keep = np.flatnonzero((nx > 0) & (ny > 0) & (np.abs(area) > 1e-12))
        count = (nx * ny)[keep]
        csum = np.cumsum(count)
        start = 0
        while start < len(keep):
            done = int(csum[start - 1]) if start else 0
            # a batch holds at most max_candidates tests; one triangle bigger than that goes in alone
            stop = max(int(np.searchsorted(csum, done + max_candidates, side="right")), start + 1)
            t, c = keep[start:stop], count[start:stop]
            start = stop
            tid = np.repeat(t, c)
            local = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
            px = u0[tid] + local % nx[tid]
            py = v0[tid] + local // nx[tid]
            dx, dy = px - U[tid, 0], py - V[tid, 0]
            b1 = (dx * (V[tid, 2] - V[tid, 0]) - (U[tid, 2] - U[tid, 0]) * dy) / area[tid]
            b2 = ((U[tid, 1] - U[tid, 0]) * dy - dx * (V[tid, 1] - V[tid, 0])) / area[tid]
            b0 = 1.0 - b1 - b2
            inside = (b0 >= -1e-9) & (b1 >= -1e-9) & (b2 >= -1e-9)
            inv = b0 * iz[tid, 0] + b1 * iz[tid, 1] + b2 * iz[tid, 2]
            pix.append((py * W + px)[inside])
            zs.append(1.0 / inv[inside])
            ids.append(np.full(int(inside.sum()), k, np.int32))
    depth = np.zeros(H * W, np.float32)
    id_img = np.full(H * W, -1, np.int32)
    if pix:
        p, zz, ii = np.concatenate(pix), np.concatenate(zs), np.concatenate(ids)
        order = np.lexsort((zz, p))
        p, zz, ii = p[order], zz[order], ii[order]
        first = np.r_[True, p[1:] != p[:-1]]
        depth[p[first]] = zz[first]
        id_img[p[first]] = ii[first]
    return depth.reshape(H, W), id_img.reshape(H, W)


# ------------------------------------------------------------- mesh truth
@dataclass(frozen=True)
class RevolutionAxis:
    """The symmetry axis of a solid-of-revolution mesh, in the mesh's own frame.

    Attributes:
        axis: (3,) unit axis direction (its sign is set by the pose: see :meth:`oriented`).
        centre: (3,) metres, the point on the axis at mid-height.
        height_m: extent of the mesh along the axis.
        radius_m: median outer radius of the slices between 10% and 90% of the height.
        radius_profile_m: (K, 2) ``[height from the bottom end along the axis, radius]`` of ring-like slices.
        principal_moments: (3,) ascending eigenvalues of the surface's second moments (m^2).
        axis_index: which of them belongs to the axis (2: a tall body, 0: a flat one).
    """

    axis: np.ndarray
    centre: np.ndarray
    height_m: float
    radius_m: float
    radius_profile_m: np.ndarray
    principal_moments: np.ndarray
    axis_index: int

    def oriented(self, up: np.ndarray) -> RevolutionAxis:
        """This axis pointing along ``up`` (mesh frame), its profile measured from the new bottom."""
        if float(self.axis @ up) >= 0:
            return self
        prof = self.radius_profile_m[::-1].copy()
        prof[:, 0] = self.height_m - prof[:, 0]
        return replace(self, axis=-self.axis, radius_profile_m=prof)


def _surface_moments(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact area-weighted centroid and covariance of a triangle surface.

    Over one triangle, ``E[p p^T] = (a a^T + b b^T + c c^T + 9 m m^T) / 12`` with ``m`` its centroid.
    """
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = float(area.sum())
    if total <= 0:
        raise InputError("the mesh has zero surface area")
    m = tri.mean(axis=1)
    mean = (area[:, None] * m).sum(axis=0) / total
    corners = tri.reshape(-1, 3)
    second = (corners * np.repeat(area, 3)[:, None]).T @ corners + 9 * (m * area[:, None]).T @ m
    return mean, second / (12 * total) - np.outer(mean, mean)


def _slice_circles(points: np.ndarray, centre: np.ndarray, axis: np.ndarray, n_slices: int) -> np.ndarray:
    """Circle fits of slices across ``axis``: rows ``[t, cx, cy, cz, r, rms]`` (t along the axis from centre)."""
    e1 = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    rel = points - centre
    t = rel @ axis
    xy = np.stack([rel @ e1, rel @ e2], axis=1)
    edges = np.linspace(t.min(), t.max(), n_slices + 1)
    rows = []
    for lo, hi in itertools.pairwise(edges):
        s = xy[(t >= lo) & (t < hi)]
        if len(s) < 30:
            continue
        A = np.c_[2 * s, np.ones(len(s))]  # Kasa: x^2 + y^2 = 2 a x + 2 b y + c
        sol = np.linalg.lstsq(A, (s**2).sum(axis=1), rcond=None)[0]
        r = float(np.sqrt(max(sol[2] + sol[0] ** 2 + sol[1] ** 2, 0.0)))
        rms = float(np.sqrt(np.mean((np.hypot(s[:, 0] - sol[0], s[:, 1] - sol[1]) - r) ** 2)))
        c3 = centre + (lo + hi) / 2 * axis + sol[0] * e1 + sol[1] * e2
        rows.append([(lo + hi) / 2, *c3, r, rms])
    return np.asarray(rows).reshape(-1, 6)


def revolution_axis(
    vertices: np.ndarray, faces: np.ndarray, equal_tol: float = 0.1, n_slices: int = 60, seed: int = 0
) -> RevolutionAxis | None:
    """The symmetry axis of a mesh that is a solid of revolution, found from the mesh itself; else None.

    1. The surface's second moments (exact, area-weighted) have two equal principal values for a body of
       revolution: the axis is the eigenvector of the third (relative gap of the pair <= ``equal_tol``, of
       the third > ``equal_tol``; otherwise the mesh is not treated as one and None is returned).
    2. The axis line is refined twice from circle fits of slices across it (area-uniform surface samples,
       seeded): a line through the centres of the ring-like slices (RMS < 5% of the radius) between 10% and
       90% of the height. Scanned meshes have a few asymmetric parts (a base, a lid) that tilt the moment
       axis a little; the wall rings do not.
    3. Height = the vertices' extent along the axis; radius = the median slice radius over 10–90% of it.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    mean, cov = _surface_moments(v, f)
    lam, vecs = np.linalg.eigh(cov)
    gap01 = (lam[1] - lam[0]) / max(lam[1], 1e-30)
    gap12 = (lam[2] - lam[1]) / max(lam[2], 1e-30)
    if gap01 <= equal_tol < gap12:
        idx = 2
    elif gap12 <= equal_tol < gap01:
        idx = 0
    else:
        return None
    axis, centre = vecs[:, idx].copy(), mean
    # area-uniform surface samples (seeded) so that slices see the wall, not the tessellation
    rng = np.random.default_rng(seed)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    pick = rng.choice(len(f), size=60000, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(len(pick))), rng.random(len(pick))
    pts = ((1 - r1)[:, None] * tri[pick, 0] + (r1 * (1 - r2))[:, None] * tri[pick, 1]
           + (r1 * r2)[:, None] * tri[pick, 2])
    for _ in range(2):
        rows = _slice_circles(pts, centre, axis, n_slices)
        t = v @ axis - centre @ axis
        lo, hi = t.min() + 0.1 * np.ptp(t), t.max() - 0.1 * np.ptp(t)
        good = rows[(rows[:, 0] >= lo) & (rows[:, 0] <= hi) & (rows[:, 5] < 0.05 * rows[:, 4])]
        if len(good) < 3:
            return None
        c = good[:, 1:4].mean(axis=0)
        d = np.linalg.svd(good[:, 1:4] - c)[2][0]
        axis = d if d @ axis >= 0 else -d
        centre = c
    rows = _slice_circles(pts, centre, axis, n_slices)
    t = v @ axis - centre @ axis
    t_min, t_max = float(t.min()), float(t.max())
    height = t_max - t_min
    ring = rows[rows[:, 5] < 0.05 * rows[:, 4]]
    body = ring[(ring[:, 0] >= t_min + 0.1 * height) & (ring[:, 0] <= t_max - 0.1 * height)]
    return RevolutionAxis(
        axis=axis,
        centre=centre + axis * (t_min + t_max) / 2,
        height_m=height,
        radius_m=float(np.median(body[:, 4])),
        radius_profile_m=np.c_[ring[:, 0] - t_min, ring[:, 4]],
        principal_moments=lam,
        axis_index=idx,
    )


# ------------------------------------------------------------------ files
def parse_associations(path: Path) -> list[tuple[int, str, str]]:
    """``[(frame id, rgb file, depth file)]`` from ``associations.txt``.

    The release's lines lack the separator between their two ``id file`` pairs
    (``1 depth/000001.png1 rgb/000001.png``), so pairs are found by pattern, not by splitting.
    """
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        pairs = re.findall(r"(\d+)\s+([\w./-]+?\.(?:png|jpe?g))", line)
        files = {Path(p).parts[0]: (int(i), p) for i, p in pairs}
        if set(files) != {"rgb", "depth"} or files["rgb"][0] != files["depth"][0]:
            raise InputError(f"{path}:{n}: expected 'id depth/<id>.png id rgb/<id>.png', got {line!r}")
        out.append((files["rgb"][0], files["rgb"][1], files["depth"][1]))
    return out


def read_handeye(path: Path) -> dict[int, RigidTransform]:
    """``{frame id: T_world_cam}`` from ``id tx ty tz qx qy qz qw`` lines (scalar-last quaternions)."""
    poses = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if len(parts) != 8:
            raise InputError(f"{path}:{n}: expected 'id tx ty tz qx qy qz qw', got {line!r}")
        i, (tx, ty, tz, qx, qy, qz, qw) = int(parts[0]), map(float, parts[1:])
        poses[i] = RigidTransform.from_quaternion((qw, qx, qy, qz), (tx, ty, tz), from_frame="cam", to_frame="world")
    return poses


def _pose_matrix(values: Any, where: str) -> RigidTransform:
    T = np.asarray(values, dtype=np.float64)
    if T.size != 16:
        raise InputError(f"{where}: a pose must be 16 numbers (4x4 row-major), got {T.size}")
    T = T.reshape(4, 4)
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > _ORTHO_REPAIR_TOL:
        raise InputError(f"{where}: rotation is not orthonormal (error {err:.1e}); fix the pose file")
    U, _, Vt = np.linalg.svd(R)
    T[:3, :3] = U @ Vt
    return RigidTransform.from_matrix(T, from_frame="obj", to_frame="world")


def _load_yaml(path: Path) -> Any:
    import yaml

    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({exc})") from exc


@dataclass
class _Mesh:
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    revolution: RevolutionAxis | None
    note: str


class TracebotDataset:
    """Tracebot frames as :class:`~transgrasp.datasets.real_sample.RealSample`, truth rendered on access.

    Args:
        root: the Tracebot folder (``ROOT`` in the module docstring).
        scenes: scene folder names to read (e.g. ``["001"]``); default all under ``ROOT/scenes``.
    """

    source = TRACEBOT_SOURCE

    def __init__(self, root: str | Path, scenes: list[str] | None = None) -> None:
        self.root = require_dir(root, "Tracebot", TRACEBOT_LAYOUT)
        cam = _load_yaml(require_file(self.root / "camera_d435.yaml", "Tracebot camera", TRACEBOT_LAYOUT))
        try:
            self.intrinsics = CameraIntrinsics.from_K(
                np.asarray(cam["camera_matrix"], float).reshape(3, 3), int(cam["image_width"]), int(cam["image_height"])
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"{self.root / 'camera_d435.yaml'}: needs image_width, image_height, camera_matrix "
                             f"(9 numbers) ({exc})") from exc
        objs = _load_yaml(require_file(self.root / "objects" / "objects.yaml", "Tracebot objects", TRACEBOT_LAYOUT))
        self._objects = {str(o["id"]): o for o in objs or []}
        self._handeye = read_handeye(require_file(self.root / "groundtruth_handeye.txt", "Tracebot camera poses",
                                                  TRACEBOT_LAYOUT))
        scene_dir = require_dir(self.root / "scenes", "Tracebot scenes", TRACEBOT_LAYOUT)
        names = sorted(p.name for p in scene_dir.iterdir() if p.is_dir()) if scenes is None else list(scenes)
        self._items: list[tuple[str, int, str, str]] = []
        self._scene_poses: dict[str, list[tuple[str, int, RigidTransform]]] = {}
        for scene in names:
            folder = require_dir(scene_dir / scene, f"Tracebot scene {scene}", TRACEBOT_LAYOUT)
            poses = _load_yaml(require_file(folder / "poses.yaml", "Tracebot object poses", TRACEBOT_LAYOUT)) or []
            counts: dict[str, int] = {}
            entries = []
            for j, p in enumerate(poses):
                oid = str(p["id"])
                if oid not in self._objects:
                    raise InputError(f"{folder / 'poses.yaml'}: object {oid!r} is not in objects/objects.yaml")
                entries.append((oid, counts.get(oid, 0), _pose_matrix(p["pose"], f"{folder / 'poses.yaml'}[{j}]")))
                counts[oid] = counts.get(oid, 0) + 1
            self._scene_poses[scene] = entries
            for fid, rgb, depth in parse_associations(require_file(folder / "associations.txt", "Tracebot frames",
                                                                   TRACEBOT_LAYOUT)):
                if fid not in self._handeye:
                    raise InputError(f"frame {fid} of scene {scene} has no camera pose in groundtruth_handeye.txt")
                self._items.append((scene, fid, rgb, depth))
        if not self._items:
            raise InputError(f"no frames under {scene_dir} (scenes {names})\nexpected layout:\n{TRACEBOT_LAYOUT}")
        self._meshes: dict[str, _Mesh] = {}

    @property
    def ids(self) -> list[str]:
        return [f"{self.root.name}/{s}/{fid:06d}" for s, fid, _, _ in self._items]

    def __len__(self) -> int:
        return len(self._items)

    def mesh(self, object_id: str) -> _Mesh:
        """The object's mesh (metres, its own frame) and its symmetry axis, loaded once per reader."""
        if object_id not in self._meshes:
            import trimesh

            entry = self._objects[object_id]
            path = require_file(self.root / "objects" / str(entry["mesh"]), "Tracebot mesh", TRACEBOT_LAYOUT)
            try:
                mesh: Any = trimesh.load(str(path), process=False, force="mesh")
            except (ValueError, OSError, KeyError, IndexError) as exc:
                raise InputError(f"{path}: cannot read the mesh ({exc})") from exc
            v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)
            note = "mesh in metres as stored"
            # the README: the .ply files are metres already; objects.yaml's scale belongs to a mm STL not used here
            if np.ptp(v, axis=0).max() > 2.0:
                v = v * float(entry.get("scale", 0.001))
                note = f"mesh scaled by {entry.get('scale', 0.001)} (it was larger than 2 m)"
            self._meshes[object_id] = _Mesh(str(entry.get("name", object_id)), v, f, revolution_axis(v, f), note)
        return self._meshes[object_id]

    def poses(self, index: int) -> tuple[RigidTransform, list[tuple[str, int, RigidTransform]]]:
        """``(T_cam_world, [(object id, instance k, T_cam_obj)])`` of frame ``index``."""
        scene, fid, _, _ = self._items[index]
        T_cam_world = self._handeye[fid].inverse()
        return T_cam_world, [(oid, k, T_cam_world @ T_world_obj) for oid, k, T_world_obj in self._scene_poses[scene]]

    def render(self, index: int, pixel_centre: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``(depth (H, W) float32 metres, ids (H, W) int32 pose-list index or -1)`` of the posed meshes."""
        _, objs = self.poses(index)
        meshes = [(T.apply(self.mesh(oid).vertices), self.mesh(oid).faces) for oid, _, T in objs]
        return render_depth(meshes, self.intrinsics, pixel_centre=pixel_centre)

    def __getitem__(self, index: int) -> RealSample:
        n = len(self)
        i = int(index) + n if int(index) < 0 else int(index)
        if not 0 <= i < n:
            raise IndexError(f"TracebotDataset: index {index} out of range for {n} frames")
        scene, fid, rgb_rel, depth_rel = self._items[i]
        folder = self.root / "scenes" / scene
        rgb = read_rgb(folder / rgb_rel)
        depth = read_depth_png(folder / depth_rel, depth_scale=1000.0)
        frame = RGBDFrame(rgb, depth, self.intrinsics)
        T_cam_world, objs = self.poses(i)
        depth_gt, _ = self.render(i)
        masks, names, truths, missing = [], [], [], []
        bench_world_z = -np.inf
        for oid, k, T_cam_obj in objs:
            mesh = self.mesh(oid)
            mask_path = folder / "masks" / f"{mesh.name}_{k:03d}_{fid:06d}.png"
            if mask_path.is_file():
                img = cv2().imread(str(mask_path), cv2().IMREAD_GRAYSCALE)
                if img is None or img.shape != frame.shape:
                    raise InputError(f"{mask_path}: not a {frame.shape[1]}x{frame.shape[0]} grey mask")
                masks.append(img > 127)
            else:
                masks.append(np.zeros(frame.shape, bool))
                missing.append(mask_path.name)
            T_world_obj = T_cam_world.inverse() @ T_cam_obj
            bench_world_z = max(bench_world_z, float(T_world_obj.apply(mesh.vertices)[:, 2].max()))
            names.append(mesh.name)
            truths.append(self._truth(mesh, T_cam_obj, T_world_obj))
        R_cw = T_cam_world.rotation
        # bench: world plane z = bench_world_z, up = -z_world; height(p_cam) = n . p_cam + offset
        normal = R_cw @ WORLD_UP
        offset = float(bench_world_z - T_cam_world.inverse().translation[2])
        return RealSample(
            name=self.ids[i],
            frame=frame,
            masks=np.stack(masks) if masks else np.zeros((0, *frame.shape), bool),
            object_names=tuple(names),
            depth_gt_m=depth_gt,
            truths=tuple(truths),
            support_plane=TablePlane(normal, offset, "cam") if objs else None,
            source=TRACEBOT_SOURCE,
            meta={
                "layout": "tracebot",
                "scene": scene,
                "frame_id": fid,
                "rgb": str(folder / rgb_rel),
                "depth": str(folder / depth_rel),
                "T_cam_world": T_cam_world.to_dict(),
                "bench_world_z_m": bench_world_z,
                "missing_masks": missing,
                "depth_gt": "meshes rendered at the poses (integer pixel centres), 0 outside their silhouettes",
            },
        )

    @staticmethod
    def _truth(mesh: _Mesh, T_cam_obj: RigidTransform, T_world_obj: RigidTransform) -> ObjectTruth:
        rev = mesh.revolution
        if rev is None:
            return ObjectTruth(mesh.name, T_cam_obj=T_cam_obj)
        up_obj = T_world_obj.rotation.T @ WORLD_UP
        rev = rev.oriented(up_obj)
        return ObjectTruth(
            mesh.name,
            T_cam_obj=T_cam_obj,
            axis_cam=T_cam_obj.apply_vectors(rev.axis),
            centre_cam=T_cam_obj.apply(rev.centre),
            radius_m=rev.radius_m,
            height_m=rev.height_m,
            radius_profile_m=rev.radius_profile_m,
        )
