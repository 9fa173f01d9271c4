"""The lab look: a finite bench of lab materials, the floor and room behind it, and its windows (object id 0).

The bench is a slab whose top is the world plane z = 0, laid out along the camera's horizontal
view direction ``d``: it reaches behind the camera (the robot stands at the bench) and ends at a
far edge. In a share of scenes (:attr:`~transgrasp.synth.config.LabConfig.bench_edge_share`) the far
edge is put where the top rows of the image still see past it, so the floor, the back wall and the
room objects (shelves, cabinets, another table, chairs, people, boxes — cheap boxes and cylinders in
varied materials at 1–4 m) show behind the bench; otherwise the bench runs beyond the top of the
image. Windows are emissive panels in the back wall facing the bench (they also light the scene).

Convention
----------
World frame: bench top z = 0, +z up, metres; ``d`` the camera's horizontal view direction, ``s``
the horizontal direction to its left (``s = z x d``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.config import SceneConfig
from transgrasp.synth.materials import coated
from transgrasp.synth.objects import concat_meshes, render_piece
from transgrasp.synth.render import RenderPiece
from transgrasp.synth.textures import BENCH_KINDS, make_bench_texture

__all__ = ["MAX_ROOM_PARTS", "ROOM_OBJECT_KINDS", "lab_world_pieces", "top_row_reach"]

ROOM_OBJECT_KINDS = ("shelf", "cabinet", "table", "chair", "person", "boxes")
#: Most render pieces one room object has (a person: clothes and head).
MAX_ROOM_PARTS = 2
#: Radius (m) added to a placement disc for the objects' own size when keeping the far edge clear of them.
_OBJECT_REACH_M = 0.08


def _frame(T_world_cam: RigidTransform, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    view = np.asarray(target, dtype=np.float64) - T_world_cam.translation
    d = np.array([view[0], view[1], 0.0])
    n = float(np.linalg.norm(d))
    d = d / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    return d, np.array([-d[1], d[0], 0.0])


def top_row_reach(T_world_cam: RigidTransform, intrinsics: CameraIntrinsics, target: np.ndarray) -> float:
    """How far beyond ``target`` (along the horizontal view direction) the image's top row meets the bench plane.

    The least over the row's left end, centre and right end; ``inf`` when one of them points at or
    above the horizon (then any far edge is in view).
    """
    d, _ = _frame(T_world_cam, target)
    eye = T_world_cam.translation
    reach = np.inf
    for u in (0.0, intrinsics.cx, intrinsics.width - 1.0):
        ray_cam = np.array([(u - intrinsics.cx) / intrinsics.fx, -intrinsics.cy / intrinsics.fy, 1.0])
        ray = T_world_cam.rotation @ ray_cam
        if ray[2] > -1e-6:
            return float(np.inf)
        hit = eye + ray * (-eye[2] / ray[2])
        reach = min(reach, float((hit - target) @ d))
    return float(reach)


def _box(ext: np.ndarray | list[float], centre: np.ndarray | list[float]) -> trimesh.Trimesh:
    m = trimesh.creation.box(np.asarray(ext, dtype=np.float64))
    m.apply_translation(np.asarray(centre, dtype=np.float64))
    return m


def _cylinder(r: float, h: float, centre: list[float]) -> trimesh.Trimesh:
    m = trimesh.creation.cylinder(radius=r, height=h, sections=16)
    m.apply_translation(centre)
    return m


def _room_object(rng: np.random.Generator, kind: str) -> list[tuple[trimesh.Trimesh, dict[str, Any]]]:
    """Parts of one room object in its own frame (origin on the floor, +x towards the camera), with BSDFs."""
    def paint(lo: float = 0.05, hi: float = 0.9, metal: float = 0.0) -> dict[str, Any]:
        return coated(rng.uniform(lo, hi, 3), float(rng.uniform(0.05, 0.5)), metallic=metal)

    if kind == "shelf":
        w, dep, h = rng.uniform([0.6, 0.3, 1.2], [1.6, 0.5, 2.2])
        parts = [_box([dep, w, 0.03], [0, 0, z]) for z in np.linspace(0.1, h, int(rng.integers(3, 6)))]
        parts += [_box([dep, 0.03, h], [0, y, h / 2]) for y in (-w / 2, w / 2)]
        for z in np.linspace(0.1, h, int(rng.integers(3, 6)))[:-1]:  # things on the shelves
            for y in rng.uniform(-w / 2 + 0.1, w / 2 - 0.1, int(rng.integers(1, 4))):
                bh = float(rng.uniform(0.08, 0.25))
                parts.append(_box([dep * 0.7, rng.uniform(0.06, 0.2), bh], [0, y, z + 0.015 + bh / 2]))
        return [(concat_meshes(parts), paint(0.1, 0.9, float(rng.random() < 0.3)))]
    if kind == "cabinet":
        w, dep, h = rng.uniform([0.5, 0.5, 0.7], [1.2, 0.7, 1.0])
        steel = rng.random() < 0.5
        bsdf = coated(rng.uniform(0.55, 0.85) * np.ones(3) * [1.0, 1.0, 1.02], float(rng.uniform(0.05, 0.3)),
                      metallic=1.0) if steel else paint(0.5, 0.95)
        return [(_box([dep, w, h], [0, 0, h / 2]), bsdf)]
    if kind == "table":
        w, dep, h = rng.uniform([1.0, 0.6, 0.72], [2.0, 0.9, 0.95])
        parts = [_box([dep, w, 0.04], [0, 0, h - 0.02])]
        parts += [_box([0.04, 0.04, h - 0.04], [sx * (dep / 2 - 0.03), sy * (w / 2 - 0.03), (h - 0.04) / 2])
                  for sx in (-1, 1) for sy in (-1, 1)]
        for _ in range(int(rng.integers(0, 4))):  # equipment on it
            e = rng.uniform([0.1, 0.1, 0.08], [0.4, 0.4, 0.45])
            parts.append(_box(e, [rng.uniform(-dep / 4, dep / 4), rng.uniform(-w / 2.5, w / 2.5), h + e[2] / 2]))
        return [(concat_meshes(parts), paint(0.1, 0.9))]
    if kind == "chair":
        seat = float(rng.uniform(0.42, 0.55))
        parts = [_box([0.46, 0.46, 0.07], [0, 0, seat]), _box([0.06, 0.44, 0.5], [-0.22, 0, seat + 0.3]),
                 _cylinder(0.03, seat, [0, 0, seat / 2]), _box([0.6, 0.06, 0.04], [0, 0, 0.04]),
                 _box([0.06, 0.6, 0.04], [0, 0, 0.04])]
        return [(concat_meshes(parts), paint(0.02, 0.35))]
    if kind == "person":
        h = float(rng.uniform(1.5, 1.9))
        legs = _box([0.22, 0.34, 0.48 * h], [0, 0, 0.24 * h])
        torso = _box([0.26, rng.uniform(0.38, 0.48), 0.34 * h], [0, 0, 0.48 * h + 0.17 * h])
        arms = [_box([0.1, 0.09, 0.32 * h], [0, y, 0.64 * h]) for y in (-0.26, 0.26)]
        head = trimesh.creation.icosphere(subdivisions=2, radius=0.1)
        head.apply_translation([0, 0, 0.82 * h + 0.1])
        skin = coated(np.array([0.75, 0.55, 0.45]) * rng.uniform(0.3, 1.1), 0.4)
        return [(concat_meshes([legs, torso, *arms]), paint(0.05, 0.8)), (head, skin)]
    boxes = []  # a stack of cardboard / storage boxes
    z = 0.0
    for _ in range(int(rng.integers(1, 4))):
        e = rng.uniform([0.3, 0.3, 0.2], [0.6, 0.7, 0.5])
        boxes.append(_box(e, [0, rng.uniform(-0.05, 0.05), z + e[2] / 2]))
        z += e[2]
    tone = rng.uniform(0.3, 0.8)
    return [(concat_meshes(boxes), coated(np.array([0.75, 0.6, 0.42]) * tone + rng.uniform(0, 0.05, 3), 0.5))]


def _bench_bsdf(rng: np.random.Generator, cfg: SceneConfig) -> tuple[dict[str, Any], dict[str, Any]]:
    lab = cfg.lab
    kinds = [k for k in BENCH_KINDS if lab.bench_materials.get(k, 0.0) > 0]
    w = np.array([lab.bench_materials[k] for k in kinds], dtype=np.float64)
    kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
    level = float(rng.uniform(*{"laminate": lab.laminate_albedo_range, "white": lab.white_albedo_range,
                                "epoxy": lab.epoxy_albedo_range, "steel": lab.steel_albedo_range,
                                "wood": (0.0, 1.0)}[kind]))
    alpha = float(rng.uniform(*{"epoxy": lab.epoxy_alpha_range, "steel": lab.steel_alpha_range}.get(
        kind, lab.matte_alpha_range)))
    tex = make_bench_texture(kind, rng, cfg.texture_size, level)
    bsdf = coated({"texture": tex}, alpha, metallic=1.0 if kind == "steel" else 0.0)
    return bsdf, {"material": kind, "level": level, "alpha": alpha}


def lab_world_pieces(rng: np.random.Generator, cfg: SceneConfig, T_world_cam: RigidTransform, target: np.ndarray,
                     intrinsics: CameraIntrinsics, spread_m: float
                     ) -> tuple[list[RenderPiece], list[tuple[np.ndarray, tuple[float, float], np.ndarray]],
                                dict[str, Any]]:
    """Bench, floor, back wall and room objects (id 0), the window panels, and the record of the draws.

    ``spread_m``: radius of the disc the objects were placed in (around the world origin); the far
    edge stays at least :attr:`~transgrasp.synth.config.LabConfig.bench_edge_margin_m` beyond it.
    Window panels are ``(T_world_panel, half_size, radiance)`` as :class:`~transgrasp.synth.render.Lighting`
    takes them (emitting along the panel's -z, towards the bench).
    """
    lab = cfg.lab
    target = np.asarray(target, dtype=np.float64)
    d, s = _frame(T_world_cam, target)
    up = np.array([0.0, 0.0, 1.0])
    cam_along = float((T_world_cam.translation - target) @ d)  # negative: the camera is behind the target
    origin_along = float(-target @ d)
    origin_side = float(-target @ s)
    far_min = origin_along + spread_m + _OBJECT_REACH_M + lab.bench_edge_margin_m
    reach = top_row_reach(T_world_cam, intrinsics, target)
    want_edge = bool(rng.random() < lab.bench_edge_share)
    if want_edge:
        hi = min(0.9 * reach, 1.5) if np.isfinite(reach) else 1.5
        far = float(rng.uniform(far_min, max(far_min, hi)))
    else:
        far = max(far_min, (reach if np.isfinite(reach) else 1.5) * float(rng.uniform(1.1, 1.6)) + 0.05)
    near = cam_along - float(rng.uniform(0.2, 0.6))
    half_w = float(rng.uniform(*lab.bench_width_m)) / 2
    room = max(0.0, half_w - (abs(origin_side) + spread_m + _OBJECT_REACH_M + 0.05))
    side = float(rng.uniform(-room, room)) if room > 0 else 0.0
    half_w = max(half_w, abs(origin_side - side) + spread_m + _OBJECT_REACH_M + 0.05)
    height = float(rng.uniform(*lab.bench_height_m))
    thick = float(rng.uniform(*lab.bench_thickness_m))
    floor_z = -height

    def world(a: float, b: float, z: float) -> np.ndarray:
        return np.array([target[0], target[1], z]) + a * d + b * s

    # the bench slab: top at z = 0, planar texture coordinates (the sides get the edge texels)
    length = far - near
    slab = trimesh.creation.box([length, 2 * half_w, thick])
    R = np.stack([d, s, up], axis=1)
    slab.apply_transform(_pose(R, world((far + near) / 2, side, -thick / 2)))
    bench_bsdf, bench_record = _bench_bsdf(rng, cfg)
    texels = float(rng.uniform(*lab.texels_per_m_range))
    rel = np.asarray(slab.vertices) - np.array([target[0], target[1], 0.0])
    uv = np.stack([rel @ d, rel @ s], axis=1) * texels / cfg.texture_size
    if bench_record["material"] == "wood":  # the texture's rings run along its x: stretch them into long grain
        uv[:, 0] *= 0.2
    pieces = [RenderPiece("table", 0, np.asarray(slab.vertices, dtype=np.float64), np.asarray(slab.faces),
                          bench_bsdf, uv=uv)]
    # floor and back wall
    wall_along = far + float(rng.uniform(*lab.wall_distance_m))
    floor = trimesh.creation.box([16.0, 16.0, 0.02])
    floor.apply_translation(world(wall_along - 8.0 + 0.05, 0.0, floor_z - 0.01))
    floor_rgb = rng.uniform(0.15, 0.6) * (1.0 + rng.uniform(-0.15, 0.15, 3))
    pieces.append(render_piece("room_floor", 0, floor, coated(np.clip(floor_rgb, 0, 1), float(rng.uniform(0.05, 0.4))),
                               smooth=False, backdrop=True))
    wall_h = float(rng.uniform(2.6, 3.6))
    wall = trimesh.creation.box([0.1, 16.0, wall_h])
    wall.apply_transform(_pose(R, world(wall_along + 0.05, 0.0, floor_z + wall_h / 2)))
    wall_rgb = np.clip(rng.uniform(0.5, 0.95) * (1.0 + rng.uniform(-0.08, 0.08, 3)), 0, 1)
    pieces.append(render_piece("room_wall", 0, wall, coated(wall_rgb, float(rng.uniform(0.3, 0.8))), smooth=False,
                               backdrop=True))
    # room objects between the bench's far edge and the wall, 1-4 m from the camera
    n_obj = int(rng.integers(lab.room_objects[0], lab.room_objects[1] + 1))
    half_fov = float(np.arctan(intrinsics.width / (2.0 * intrinsics.fx)))
    objects: list[dict[str, Any]] = []
    for i in range(n_obj):
        kind = ROOM_OBJECT_KINDS[int(rng.integers(len(ROOM_OBJECT_KINDS)))]
        parts = _room_object(rng, kind)
        lo = max(far + 0.45, cam_along + lab.room_object_distance_m[0])
        hi = min(wall_along - 0.4, cam_along + lab.room_object_distance_m[1])
        a_u, b_u, yaw_u = rng.random(), rng.uniform(-1.0, 1.0), rng.uniform(-0.35, 0.35)
        if lo > hi:
            continue
        a = lo + a_u * (hi - lo)
        b = b_u * (a - cam_along) * np.tan(half_fov + np.radians(10.0))
        yaw = float(np.pi + yaw_u)  # +x of the object towards the camera, give or take 20°
        Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        T = _pose(R @ Rz, world(a, b, floor_z))
        for k, (mesh, bsdf) in enumerate(parts[:MAX_ROOM_PARTS]):
            mesh = mesh.copy()
            mesh.apply_transform(T)
            pieces.append(render_piece(f"room{i}_part{k}", 0, mesh, bsdf, smooth=False, backdrop=True))
        objects.append({"kind": kind, "along_m": a, "side_m": float(b)})
    # windows in the back wall: panels emitting towards the bench
    windows: list[tuple[np.ndarray, tuple[float, float], np.ndarray]] = []
    window_record = []
    Rw = np.stack([s, up, d], axis=1)  # local -z = -d: towards the camera
    for _ in range(int(rng.integers(lab.windows[0], lab.windows[1] + 1))):
        ww, wh = rng.uniform([0.8, 0.8], [2.4, 1.7])
        bottom = float(rng.uniform(0.7, 1.1))
        wh = min(wh, wall_h - bottom - 0.1)
        lat = float(rng.uniform(-2.5, 2.5))
        radiance = float(rng.uniform(*lab.window_radiance_range))
        sky = np.array([1.0, 1.0, 1.0]) + rng.uniform(-0.05, 0.1) * np.array([-1.0, 0.0, 1.0])  # slightly blue
        T = _pose(Rw, world(wall_along - 0.01, lat, floor_z + bottom + wh / 2))
        windows.append((T, (float(ww / 2), float(wh / 2)), sky * radiance))
        window_record.append({"width_m": float(ww), "height_m": float(wh), "side_m": lat, "radiance": radiance})
    record = {
        "table_texture": f"lab_{bench_record['material']}",
        "bench": {**bench_record, "far_edge_m": far, "near_edge_m": near, "half_width_m": half_w, "side_m": side,
                  "height_m": height, "thickness_m": thick, "texels_per_m": texels,
                  "edge_wanted": want_edge, "top_row_reach_m": None if not np.isfinite(reach) else reach,
                  "edge_in_view": bool(far < reach)},
        "wall": {"distance_m": wall_along, "height_m": wall_h},
        "room_objects": objects,
        "windows": window_record,
        "view_dir_world": d.tolist(),
    }
    return pieces, windows, record


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T
