"""Mitsuba 3 rendering of a bench scene: path-traced RGB and the ground-truth AOV pass.

A scene reaches the renderer as a list of :class:`RenderPiece` (a triangle mesh in the
world frame with its material and the object it belongs to) plus lights and a camera.

Nested dielectrics
------------------
Mitsuba's ``dielectric`` is an *interface*: ``int_ior`` on the side the normal points
away from, ``ext_ior`` on the side it points to. A liquid inside glass therefore is not a
second closed dielectric inside the glass solid (coincident surfaces with the wrong IOR
pairs), but three interfaces, built by :func:`transgrasp.synth.scene.vessel_pieces`:
glass/air (the glass surface where it is dry), liquid/glass (the wetted inner wall,
normals out of the liquid, ``int_ior = 1.33``, ``ext_ior`` = the glass IOR) and liquid/air
(the free surface). Colour comes from Beer–Lambert absorption in a ``homogeneous``
medium (albedo 0) attached as the liquid's interior, rendered with ``volpath``; opaque
liquids are a smooth ``plastic`` (dielectric coating over a diffuse base).

Determinism
-----------
Film accumulation with several samples per pixel is a parallel scatter-add whose order
varies between runs (the last float bit changes, and an 8-bit pixel now and then). The RGB
pass therefore renders one sample per pixel on a film ``sx x sy`` times finer
(``sx * sy = spp``, one stratum each) and averages the blocks in numpy: same seed, same bytes.

Ground truth
------------
The ``aov`` integrator (depth, sh_normal, shape_index) at one sample per pixel with the
``stratified`` sampler's jitter off, so every value belongs to the pixel centre. Shape
indices are mapped to object ids through the ids of ``scene.shapes()`` at run time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.camera import aov_depth_to_planar, mitsuba_sensor_dict

__all__ = [
    "GroundTruth",
    "Lighting",
    "RenderPiece",
    "render_ground_truth",
    "render_rgb_linear",
    "select_variant",
    "spp_grid",
]

_VARIANT: dict[str, str] = {}

_PROBE = (
    "import mitsuba as mi; mi.set_variant({v!r}); "
    "s = mi.load_dict({{'type': 'scene', 'integrator': {{'type': 'path'}}, 'sphere': {{'type': 'sphere'}}, "
    "'sensor': {{'type': 'perspective', "
    "'to_world': mi.ScalarTransform4f().look_at(origin=[0, 0, 3], target=[0, 0, 0], up=[0, 1, 0]), "
    "'film': {{'type': 'hdrfilm', 'width': 8, 'height': 8}}}}}}); mi.render(s, spp=1)"
)


def select_variant(preferred: str = "llvm_ad_rgb", fallback: str = "scalar_rgb") -> str:
    """Set and return a working Mitsuba variant, probing ``preferred`` with a tiny render in a subprocess.

    The probe runs out of process because a missing LLVM library can abort the
    interpreter rather than raise. When it fails, ``fallback`` is used with a warning that
    says what to install. The choice is cached per process.
    """
    import mitsuba as mi

    key = f"{preferred}|{fallback}"
    if key not in _VARIANT:
        if preferred not in mi.variants():
            raise InputError(f"Mitsuba variant {preferred!r} is not built; available: {mi.variants()}")
        chosen = preferred
        if preferred != fallback and not preferred.startswith("scalar"):
            probe = subprocess.run(
                [sys.executable, "-c", _PROBE.format(v=preferred)], capture_output=True, text=True, timeout=120,
                env={**os.environ, "DRJIT_NUM_THREADS": "1"},
            )
            if probe.returncode != 0:
                tail = (probe.stderr or probe.stdout).strip().splitlines()[-1:] or ["no output"]
                warnings.warn(
                    f"Mitsuba variant {preferred!r} does not run here ({tail[0]}); falling back to {fallback!r}, "
                    "about 2.5x slower. Install libllvm19 (apt-get install libllvm19) for the fast variant.",
                    RuntimeWarning,
                    stacklevel=2,
                )
                chosen = fallback
        _VARIANT[key] = chosen
    mi.set_variant(_VARIANT[key])
    return _VARIANT[key]


@dataclass
class RenderPiece:
    """One triangle mesh of the scene with its material.

    Attributes:
        name: unique shape id in the Mitsuba scene.
        object_id: instance id it belongs to (0 = background: table, wall).
        vertices_world: (V, 3) float, metres, world frame.
        faces: (F, 3) int vertex indices (counter-clockwise seen from the normal side).
        bsdf: Mitsuba BSDF dict; a numpy (H, W, 3) sRGB array under ``"texture"`` becomes a bitmap.
        vertex_normals: optional (V, 3) unit shading normals.
        uv: optional (V, 2) texture coordinates.
        medium: optional ``{"sigma_a_per_m": (3,)}`` absorbing interior medium (Beer–Lambert).
        see_through: True for pieces a stereo IR projector sees through (glass, clear or tinted liquid).
    """

    name: str
    object_id: int
    vertices_world: np.ndarray
    faces: np.ndarray
    bsdf: dict[str, Any]
    vertex_normals: np.ndarray | None = None
    uv: np.ndarray | None = None
    medium: dict[str, Any] | None = None
    see_through: bool = False


@dataclass
class Lighting:
    """Environment plus area lights.

    Attributes:
        envmap_rgb: (h, 2h, 3) float32 linear radiance, equirectangular, world z up.
        envmap_scale: multiplier on the environment radiance.
        panels: list of ``(T_world_panel 4x4, half_size_m (2,), radiance_rgb (3,))``; a
            panel is a rectangle emitting along its local -z (down onto the bench).
    """

    envmap_rgb: np.ndarray
    envmap_scale: float = 1.0
    panels: list[tuple[np.ndarray, tuple[float, float], np.ndarray]] = field(default_factory=list)


@dataclass
class GroundTruth:
    """Ground truth at pixel centres.

    Attributes:
        depth_m: (H, W) float32 planar z, 0 = nothing hit.
        normals_cam: (H, W, 3) float32 unit normals, camera frame (OpenCV), facing the camera; 0 where no hit.
        instance_ids: (H, W) int32 object ids, 0 = background or nothing hit.
    """

    depth_m: np.ndarray
    normals_cam: np.ndarray
    instance_ids: np.ndarray


def spp_grid(spp: int) -> tuple[int, int]:
    """Split ``spp`` into ``(sx, sy)`` with ``sx * sy == spp`` and ``sx >= sy`` as square as possible."""
    if int(spp) != spp or spp < 1:
        raise InputError(f"samples per pixel must be a positive integer, got {spp!r}")
    sy = int(np.floor(np.sqrt(spp)))
    while spp % sy:
        sy -= 1
    return int(spp) // sy, sy


def _srgb_to_linear(img: np.ndarray) -> np.ndarray:
    img = np.clip(np.asarray(img, dtype=np.float32), 0.0, 1.0)
    return np.where(img <= 0.04045, img / 12.92, ((img + 0.055) / 1.055) ** 2.4).astype(np.float32)


def _resolve(value: Any) -> Any:
    """Turn numpy textures inside a BSDF dict into Mitsuba bitmaps (recursively)."""
    import mitsuba as mi

    if isinstance(value, dict):
        if "texture" in value:
            tex = np.ascontiguousarray(_srgb_to_linear(value["texture"]))
            out = {"type": "bitmap", "bitmap": mi.Bitmap(tex), "raw": True, "filter_type": "bilinear"}
            if "uv_scale" in value:
                s = float(value["uv_scale"])
                out["to_uv"] = mi.ScalarTransform4f().scale([s, s, 1.0])
            return out
        return {k: _resolve(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return {"type": "rgb", "value": [float(x) for x in value]}
    return value


def _mesh(piece: RenderPiece, with_medium: bool) -> Any:
    import mitsuba as mi

    v = np.ascontiguousarray(piece.vertices_world, dtype=np.float32)
    f = np.ascontiguousarray(piece.faces, dtype=np.uint32)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InputError(f"render piece {piece.name!r}: need (V,3) vertices and (F>0,3) faces")
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(_resolve(piece.bsdf))
    if with_medium and piece.medium is not None:
        sigma = np.maximum(np.asarray(piece.medium["sigma_a_per_m"], dtype=np.float64), 1e-4)
        scale = float(sigma.max())
        props["interior"] = mi.load_dict(
            {"type": "homogeneous", "albedo": 0.0, "scale": scale,
             "sigma_t": {"type": "rgb", "value": [float(s / scale) for s in sigma]}}
        )
    has_n = piece.vertex_normals is not None
    has_uv = piece.uv is not None
    mesh = mi.Mesh(piece.name, len(v), len(f), props, has_vertex_normals=has_n, has_vertex_texcoords=has_uv)
    params = mi.traverse(mesh)

    def put(key: str, array: np.ndarray, dtype: type) -> None:
        # the buffer's own type works in every variant (dr.llvm Float in llvm, dr.scalar ArrayX in scalar)
        params[key] = type(params[key])(np.ascontiguousarray(array, dtype=dtype).ravel())

    put("vertex_positions", v, np.float32)
    put("faces", f, np.uint32)
    if has_n:
        put("vertex_normals", np.asarray(piece.vertex_normals), np.float32)
    if has_uv:
        put("vertex_texcoords", np.asarray(piece.uv), np.float32)
    params.update()
    return mesh


def _emitters(lighting: Lighting) -> dict[str, Any]:
    import mitsuba as mi

    env = np.ascontiguousarray(lighting.envmap_rgb, dtype=np.float32)
    # Mitsuba's envmap has +y up; rotate so its up is the world +z.
    out: dict[str, Any] = {
        "env": {
            "type": "envmap",
            "bitmap": mi.Bitmap(env),
            "scale": float(lighting.envmap_scale),
            "to_world": mi.ScalarTransform4f().rotate(axis=[1, 0, 0], angle=90.0),
        }
    }
    for i, (T, half, radiance) in enumerate(lighting.panels):
        M = np.asarray(T, dtype=np.float64) @ np.diag([half[0], half[1], 1.0, 1.0])
        out[f"panel{i}"] = {
            "type": "rectangle",
            "flip_normals": True,  # a rectangle emits along +z; the panel faces down
            "to_world": mi.ScalarTransform4f(M.tolist()),
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [float(x) for x in radiance]}},
        }
    return out


def render_rgb_linear(
    pieces: list[RenderPiece],
    lighting: Lighting,
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    spp: int = 64,
    seed: int = 0,
    max_depth: int = 16,
    rr_depth: int = 8,
) -> np.ndarray:
    """Path-traced linear RGB radiance, (H, W, 3) float32 (deterministic for a seed).

    ``volpath`` is used when a piece carries an absorbing medium, ``path`` otherwise.
    """
    import mitsuba as mi

    sx, sy = spp_grid(spp)
    W, H = intrinsics.width, intrinsics.height
    use_media = any(p.medium is not None for p in pieces)
    scene_dict: dict[str, Any] = {
        "type": "scene",
        "integrator": {"type": "volpath" if use_media else "path", "max_depth": int(max_depth),
                       "rr_depth": int(rr_depth)},
        "sensor": mitsuba_sensor_dict(
            intrinsics, T_world_cam, film_width=W * sx, film_height=H * sy,
            sampler={"type": "independent", "sample_count": 1},
        ),
        **_emitters(lighting),
    }
    for piece in pieces:
        scene_dict[piece.name] = _mesh(piece, with_medium=True)
    scene = mi.load_dict(scene_dict, optimize=False)
    rendered = mi.render(scene, spp=1, seed=int(seed) & 0x7FFFFFFF)  # type: ignore[arg-type]
    img = np.array(rendered, dtype=np.float32)[..., :3]
    img = np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0)
    return img.reshape(H, sy, W, sx, 3).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)


def render_ground_truth(
    pieces: list[RenderPiece],
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
) -> GroundTruth:
    """AOV pass at pixel centres: planar depth, camera-frame normals and object ids."""
    import mitsuba as mi

    if not pieces:
        H, W = intrinsics.shape
        return GroundTruth(np.zeros((H, W), np.float32), np.zeros((H, W, 3), np.float32), np.zeros((H, W), np.int32))
    scene_dict: dict[str, Any] = {
        "type": "scene",
        "integrator": {"type": "aov", "aovs": "dd:depth,nn:sh_normal,si:shape_index"},
        "sensor": mitsuba_sensor_dict(intrinsics, T_world_cam),
    }
    names = set()
    for piece in pieces:
        if piece.name in names:
            raise InputError(f"two render pieces are named {piece.name!r}; names must be unique")
        names.add(piece.name)
        scene_dict[piece.name] = _mesh(piece, with_medium=False)
    scene = mi.load_dict(scene_dict, optimize=False)
    rendered = mi.render(scene, spp=1, seed=0)  # type: ignore[arg-type]
    out = np.array(rendered, dtype=np.float32)
    depth_aov, n_world, shape_idx = out[..., 0], out[..., 1:4], np.rint(out[..., 4]).astype(np.int64)
    hit = depth_aov > 0
    by_name = {p.name: p.object_id for p in pieces}
    # shape_index is 1 + the position in scene.shapes() (0 = miss); map positions to object ids now.
    lut = np.zeros(len(scene.shapes()) + 1, dtype=np.int32)
    for i, shape in enumerate(scene.shapes()):
        lut[i + 1] = by_name.get(shape.id(), 0)
    ids = np.where(hit, lut[np.clip(shape_idx, 0, len(lut) - 1)], 0).astype(np.int32)
    R = T_world_cam.rotation
    n_cam = n_world @ R  # R^T n, row-vector form
    u = (np.arange(intrinsics.width) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) - intrinsics.cy) / intrinsics.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((1, 1))), axis=-1)
    facing_away = np.sum(n_cam * rays, axis=-1) > 0
    n_cam = np.where(facing_away[..., None], -n_cam, n_cam)
    norm = np.linalg.norm(n_cam, axis=-1, keepdims=True)
    n_cam = np.where(hit[..., None] & (norm > 1e-6), n_cam / np.maximum(norm, 1e-12), 0.0).astype(np.float32)
    return GroundTruth(aov_depth_to_planar(depth_aov, intrinsics), n_cam, ids)
