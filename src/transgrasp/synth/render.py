"""Mitsuba 3 rendering of a bench scene: path-traced RGB and the ground-truth AOV pass.

A scene reaches the renderer as a list of :class:`RenderPiece` (a triangle mesh in the
world frame with its material and the object it belongs to) plus lights and a camera.

Nested dielectrics
------------------
Mitsuba's ``dielectric`` is an *interface*: ``int_ior`` on the side the normal points
away from, ``ext_ior`` on the side it points to. A liquid inside glass therefore is not a
second closed dielectric inside the glass solid (coincident surfaces with the wrong IOR
pairs), but three interfaces, built by :func:`transgrasp.synth.vessels.vessel_pieces`:
glass/air (the glass surface where it is dry), liquid/glass (the wetted inner wall,
normals out of the liquid, ``int_ior = 1.33``, ``ext_ior`` = the glass IOR) and liquid/air
(the free surface). Colour comes from Beer–Lambert absorption in a ``homogeneous``
medium (albedo 0) attached as the liquid's interior, rendered with ``volpath``; opaque
liquids are a smooth ``plastic`` (dielectric coating over a diffuse base).

Integrators
-----------
In the JIT variants (``llvm_ad_rgb``) the RGB pass is :mod:`transgrasp.synth.integrator`: a
path tracer that handles the smooth dielectric interfaces itself (IOR and liquid absorption
read from per-shape tables, Beer–Lambert analytic) so one compiled kernel serves every scene;
there the dielectric pieces carry a shared placeholder BSDF and media are not attached; its
shadow rays pass glass unless ``caustics`` is asked for (see the integrator's notes). The
``scalar_rgb`` fallback uses Mitsuba's ``path`` (``volpath`` with the homogeneous media when
a liquid absorbs; ``roughdielectric`` for a hazy plastic), which always traces caustics.
Scalar parameters of the remaining plugins (roughness, emitter scale, panel poses) are made
opaque after loading, so they are kernel inputs, not constants.

Determinism
-----------
JIT: samples of a pixel are consecutive lanes summed by ``dr.block_sum`` (fixed order).
Scalar: film accumulation with several samples per pixel is a scatter-add whose order is not
fixed, so the fallback renders one sample per pixel on a film ``sx x sy`` times finer
(``sx * sy = spp``, one stratum each) and averages the blocks in numpy. Same seed, same bytes.

Ground truth
------------
The ``aov`` integrator (depth, sh_normal, shape_index) at one sample per pixel with the
``stratified`` sampler's jitter off, so every value belongs to the pixel centre. Shape
indices are mapped to object ids through the ids of ``scene.shapes()`` at run time.
:func:`render_views` renders it from the same loaded scene as the RGB pass (a second sensor);
:func:`render_ground_truth` alone builds the meshes with one shared diffuse BSDF (what a
surface reflects does not change depth, normals or ids).
"""

from __future__ import annotations

import gc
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
    "render_views",
    "reserve_bsdfs",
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
        backdrop: True for the room behind the bench (floor, walls, furniture): in the JIT renderer a path
            ends where it meets one after a non-specular bounce, unless ``backdrop_indirect`` is asked for.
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
    backdrop: bool = False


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


def _is_jit(variant: str) -> bool:
    return not variant.startswith("scalar")


_SHARED: dict[tuple[str, str], Any] = {}


def _shared(name: str) -> Any:
    """Mitsuba objects loaded once per variant and shared by every scene.

    ``diffuse``: the BSDF of ground-truth-only meshes. ``black``: the back of the light panels.
    ``interface``: the placeholder BSDF of
    dielectric interfaces in the JIT RGB scene (the integrator never evaluates it; a delta BSDF
    so nothing samples emitters from it). ``aov``: the ground-truth integrator.
    """
    import mitsuba as mi

    key = (str(mi.variant()), name)
    if key not in _SHARED:
        specs: dict[str, dict[str, Any]] = {
            "diffuse": {"type": "diffuse"},
            "black": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}},
            "interface": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0},
            "aov": {"type": "aov", "aovs": "dd:depth,nn:sh_normal,si:shape_index"},
        }
        _SHARED[key] = mi.load_dict(specs[name])
    return _SHARED[key]


# ----------------------------------------------------------------- kernel reuse
# Dr.Jit compiles one megakernel per distinct program; the program includes the call tables of
# every live plugin instance (their number per kind sets offsets in the kernel). A scene with a
# different number of BSDFs, shapes or emitters therefore compiles again (~0.5 s). In the JIT
# RGB scene the counts are held fixed: BSDFs come from a per-process pool whose instances are
# re-parametrised per scene (through mi.traverse, values opaque), the three panel slots always
# exist, and the shape count is padded (to the run's largest scene, else to a multiple of
# _SHAPE_BUCKET) with hidden triangles. Dr.Jit's packet gathers are off for the render: whether
# it packs a gather depends on buffer sizes, which would again make kernels differ.

#: Plugin parameters updated per scene when a pooled BSDF is reused (the rest of a spec is fixed).
_POOLED_PARAMS: dict[str, tuple[str, ...]] = {
    "principled": ("base_color", "roughness", "metallic"),
    "plastic": ("diffuse_reflectance",),
    "diffuse": ("reflectance",),
}
_SHAPE_BUCKET = 8
#: Emitter panels every JIT scene has (ceiling panels, lab windows, dark spares): one count, one kernel.
_PANEL_SLOTS = 5
#: Far below the table, where no camera or light path goes (metres).
_HIDDEN_Z_M = -50.0
_POOL: dict[tuple[str, str], list[Any]] = {}


def _signature(spec: dict[str, Any]) -> str | None:
    """What a pooled BSDF must share with ``spec`` to stand in for it; None = not poolable."""
    kind = spec.get("type")
    if kind not in _POOLED_PARAMS or any(isinstance(v, dict) and "texture" not in v for v in spec.values()):
        return None
    parts = [str(kind)]
    for key in sorted(k for k in spec if k != "type"):
        value = spec[key]
        if key not in _POOLED_PARAMS[str(kind)]:
            parts.append(f"{key}={value!r}")  # compiled into the kernel: part of the identity
        elif isinstance(value, dict):
            parts.append(f"{key}:texture{np.asarray(value['texture']).shape}")
        elif np.ndim(value) == 1:
            parts.append(f"{key}:rgb")
        else:
            parts.append(f"{key}:float")
    return "|".join(parts)


def _set_pooled(bsdf: Any, spec: dict[str, Any]) -> None:
    """Write ``spec``'s per-scene parameters into a pooled BSDF (as opaque values)."""
    import drjit as dr
    import mitsuba as mi

    params = mi.traverse(bsdf)
    for key in _POOLED_PARAMS[str(spec["type"])]:
        if key not in spec:
            continue
        value = spec[key]
        if isinstance(value, dict):
            params[f"{key}.data"] = mi.TensorXf(np.ascontiguousarray(_srgb_to_linear(value["texture"])))
            continue
        new: Any
        if np.ndim(value) == 1:
            new = mi.Color3f(*[float(x) for x in value])
        else:
            new = mi.Float(float(value))
        dr.make_opaque(new)
        params[f"{key}.value"] = new
    params.update()


class _BsdfPool:
    """Hands out pooled BSDF instances for one scene (each instance to one piece)."""

    def __init__(self) -> None:
        import mitsuba as mi

        self._variant = str(mi.variant())
        self._used: dict[str, int] = {}

    def get(self, spec: dict[str, Any]) -> Any:
        import mitsuba as mi

        sig = _signature(spec)
        if sig is None:
            return mi.load_dict(_resolve(spec))
        pool = _POOL.setdefault((self._variant, sig), [])
        i = self._used.get(sig, 0)
        self._used[sig] = i + 1
        if i == len(pool):  # a scene needing more than ever before: the pool (and the kernel) grows once
            pool.append(_new_pooled(spec))
        _set_pooled(pool[i], spec)
        return pool[i]


def reserve_bsdfs(specs: list[dict[str, Any]]) -> None:
    """Pre-fill the BSDF pool so every scene finds the same instances (call once before rendering).

    ``specs``: one spec per instance a scene may need at most (e.g. from
    :func:`transgrasp.synth.scene.bsdf_capacity`); the pool only grows.
    """
    import mitsuba as mi

    variant = str(mi.variant())
    need: dict[str, list[dict[str, Any]]] = {}
    for spec in specs:
        sig = _signature(spec)
        if sig is not None:
            need.setdefault(sig, []).append(spec)
    for sig, group in need.items():
        pool = _POOL.setdefault((variant, sig), [])
        for spec in group[len(pool):]:
            pool.append(_new_pooled(spec))


def _new_pooled(spec: dict[str, Any]) -> Any:
    """A pool instance whose per-scene parameters are opaque from the start (its kernel code never changes)."""
    import mitsuba as mi

    bsdf = mi.load_dict(_resolve(spec))
    _set_pooled(bsdf, spec)
    return bsdf


def _hidden_piece(name: str) -> RenderPiece:
    """A tiny triangle where nothing looks: pads the shape count (see the kernel-reuse note)."""
    v = np.array([[0.0, 0.0, _HIDDEN_Z_M], [1e-4, 0.0, _HIDDEN_Z_M], [0.0, 1e-4, _HIDDEN_Z_M]])
    return RenderPiece(name, 0, v, np.array([[0, 2, 1]]), {"type": "diffuse"})


def _is_interface(piece: RenderPiece) -> bool:
    return piece.bsdf.get("type") == "dielectric"


def _interface_entry(piece: RenderPiece) -> tuple[float, np.ndarray, float]:
    """``(int_ior / ext_ior, sigma_a of the interior, GGX alpha)`` of a dielectric piece."""
    eta = float(piece.bsdf.get("int_ior", 1.5046)) / float(piece.bsdf.get("ext_ior", 1.000277))
    sigma = np.zeros(3) if piece.medium is None else np.asarray(piece.medium["sigma_a_per_m"], dtype=np.float64)
    return eta, sigma, float(piece.bsdf.get("alpha", 0.0))


def _scalar_bsdf(spec: dict[str, Any]) -> dict[str, Any]:
    """A dielectric with a non-zero ``alpha`` is Mitsuba's ``roughdielectric`` (GGX) in the scalar fallback."""
    if spec.get("type") == "dielectric" and float(spec.get("alpha", 0.0)) > 0:
        return {**spec, "type": "roughdielectric", "distribution": "ggx"}
    return {k: v for k, v in spec.items() if not (k == "alpha" and spec.get("type") == "dielectric")}


def _check_piece(piece: RenderPiece) -> tuple[np.ndarray, np.ndarray]:
    v = np.ascontiguousarray(piece.vertices_world, dtype=np.float32)
    f = np.ascontiguousarray(piece.faces, dtype=np.uint32)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InputError(f"render piece {piece.name!r}: need (V,3) vertices and (F>0,3) faces")
    return v, f


def _mesh(piece: RenderPiece, bsdf: Any, medium: Any = None, emitter: Any = None) -> Any:
    """A Mitsuba mesh of ``piece`` with a loaded ``bsdf`` (and optionally an interior medium, an emitter)."""
    import mitsuba as mi

    v, f = _check_piece(piece)
    props = mi.Properties()
    props["bsdf"] = bsdf
    if medium is not None:
        props["interior"] = medium
    if emitter is not None:
        props["emitter"] = emitter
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


def _medium(piece: RenderPiece) -> Any:
    import mitsuba as mi

    if piece.medium is None:
        return None
    sigma = np.maximum(np.asarray(piece.medium["sigma_a_per_m"], dtype=np.float64), 1e-4)
    scale = float(sigma.max())
    return mi.load_dict({"type": "homogeneous", "albedo": 0.0, "scale": scale,
                         "sigma_t": {"type": "rgb", "value": [float(s / scale) for s in sigma]}})


def _panel_mesh(name: str, T_world_panel: np.ndarray, half: tuple[float, float], radiance: np.ndarray,
                sampling_weight: float = 1.0) -> Any:
    """A rectangular area light as a two-triangle mesh emitting along its local -z (down onto the bench).

    A mesh rather than Mitsuba's ``rectangle``, whose frame is compiled into the kernel.
    """
    import mitsuba as mi

    corners = np.array([[-half[0], -half[1], 0.0], [half[0], -half[1], 0.0], [half[0], half[1], 0.0],
                        [-half[0], half[1], 0.0]])
    T = np.asarray(T_world_panel, dtype=np.float64)
    v = corners @ T[:3, :3].T + T[:3, 3]
    faces = np.array([[0, 2, 1], [0, 3, 2]])  # clockwise seen from above: the normal is the panel's -z
    piece = RenderPiece(name, 0, v, faces, {"type": "diffuse"})
    emitter = mi.load_dict({"type": "area", "radiance": {"type": "rgb", "value": [float(x) for x in radiance]},
                            "sampling_weight": float(sampling_weight)})
    return _mesh(piece, _shared("black"), emitter=emitter)


def _emitters(lighting: Lighting, panel_slots: int = 0) -> dict[str, Any]:
    """Environment and panels; with ``panel_slots``, unused slots become dark panels no sampler picks."""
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
        out[f"panel{i}"] = _panel_mesh(f"panel{i}", T, half, np.asarray(radiance, dtype=np.float64))
    hidden = np.eye(4)
    hidden[2, 3] = _HIDDEN_Z_M
    for i in range(len(lighting.panels), panel_slots):
        # distinct channels keep the same (RGB) radiance plugin as a real panel's; weight 0: never sampled
        out[f"panel{i}"] = _panel_mesh(f"panel{i}", hidden, (1e-4, 1e-4), np.array([1e-9, 2e-9, 3e-9]), 0.0)
    return out


_BUFFERS = ("vertex_positions", "vertex_normals", "vertex_texcoords", "faces", ".data")


def _make_params_opaque(scene: Any) -> None:
    """Turn the scalar parameters of the loaded plugins into kernel inputs.

    Roughness, emitter scale and radiance, panel poses are otherwise baked into the compiled
    kernel as constants, and each random scene would compile its own (~0.5-1 s of LLVM).
    """
    import drjit as dr
    import mitsuba as mi

    params = mi.traverse(scene)
    changed = False
    for key in list(params.keys()):
        if key.endswith(_BUFFERS):
            continue
        value = params[key]
        matrix = getattr(value, "matrix", None)
        leaf = matrix if matrix is not None else value
        if not dr.is_jit_v(leaf) or getattr(leaf, "state", None) == dr.VarState.Evaluated:
            continue  # a Python scalar (a plugin constant) or already a kernel input
        dr.make_opaque(value)
        params[key] = value
        changed = True
    if changed:
        params.update()


def _load_scene(pieces: list[RenderPiece], intrinsics: CameraIntrinsics, T_world_cam: RigidTransform, *,
                lighting: Lighting | None, spp: int = 1, variant: str = "", shape_slots: int = 0) -> Any:
    """One Mitsuba scene: sensor 0 is the ground-truth sensor, sensor 1 (with ``lighting``) the RGB sensor.

    Without ``lighting`` the meshes share one diffuse BSDF (ground truth only). With it they
    get their own BSDFs; in JIT variants dielectric pieces get the shared placeholder and no
    medium (the integrator handles them), in scalar variants their real dielectric and medium.
    """
    import mitsuba as mi

    names: set[str] = set()
    for piece in pieces:
        if piece.name in names or piece.name.startswith(("sensor_", "hidden", "panel", "env")):
            raise InputError(f"render piece name {piece.name!r} is used twice or reserved; names must be unique "
                             "and must not start with sensor_, hidden, panel or env")
        names.add(piece.name)
    scene_dict: dict[str, Any] = {"type": "scene", "sensor_gt": mitsuba_sensor_dict(intrinsics, T_world_cam)}
    if lighting is None:
        diffuse = _shared("diffuse")
        for piece in pieces:
            scene_dict[piece.name] = _mesh(piece, diffuse)
        return mi.load_dict(scene_dict, optimize=False)
    jit = _is_jit(variant)
    W, H = intrinsics.width, intrinsics.height
    if jit:
        rgb_sensor = mitsuba_sensor_dict(intrinsics, T_world_cam, sampler={"type": "independent", "sample_count": 1})
    else:
        sx, sy = spp_grid(spp)
        rgb_sensor = mitsuba_sensor_dict(intrinsics, T_world_cam, film_width=W * sx, film_height=H * sy,
                                         sampler={"type": "independent", "sample_count": 1})
    scene_dict["sensor_rgb"] = rgb_sensor
    if not jit:
        scene_dict.update(_emitters(lighting))
        for piece in pieces:
            scene_dict[piece.name] = _mesh(piece, mi.load_dict(_resolve(_scalar_bsdf(piece.bsdf))), _medium(piece))
        return mi.load_dict(scene_dict, optimize=False)
    # at least one dark slot: its zero sampling weight keeps Mitsuba on its weighted emitter
    # distribution (with all weights equal it switches to a uniform choice: another kernel)
    scene_dict.update(_emitters(lighting, panel_slots=max(_PANEL_SLOTS, len(lighting.panels) + 1)))
    pool = _BsdfPool()
    for piece in pieces:
        bsdf = _shared("interface") if _is_interface(piece) else pool.get(piece.bsdf)
        scene_dict[piece.name] = _mesh(piece, bsdf)
    n_hidden = shape_slots - len(pieces) if shape_slots >= len(pieces) else -len(pieces) % _SHAPE_BUCKET
    for k in range(n_hidden):
        scene_dict[f"hidden{k}"] = _mesh(_hidden_piece(f"hidden{k}"), _shared("diffuse"))
    scene = mi.load_dict(scene_dict, optimize=False)
    _make_params_opaque(scene)
    return scene


def _sensor(scene: Any, name: str) -> Any:
    for sensor in scene.sensors():
        if sensor.id() == name:
            return sensor
    raise InputError(f"internal: the scene has no sensor {name!r}")


def _ground_truth(scene: Any, pieces: list[RenderPiece], intrinsics: CameraIntrinsics,
                  T_world_cam: RigidTransform) -> GroundTruth:
    import mitsuba as mi

    rendered = mi.render(scene, sensor=_sensor(scene, "sensor_gt"), integrator=_shared("aov"), spp=1,
                         seed=0)  # type: ignore[arg-type]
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


def _empty_ground_truth(intrinsics: CameraIntrinsics) -> GroundTruth:
    H, W = intrinsics.shape
    return GroundTruth(np.zeros((H, W), np.float32), np.zeros((H, W, 3), np.float32), np.zeros((H, W), np.int32))


def render_views(
    pieces: list[RenderPiece],
    lighting: Lighting,
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    spp: int = 64,
    seed: int = 0,
    max_depth: int = 12,
    rr_depth: int = 5,
    shape_slots: int = 0,
    caustics: bool = False,
    backdrop_indirect: bool = False,
) -> tuple[np.ndarray, GroundTruth]:
    """Path-traced linear RGB radiance (H, W, 3) float32 and the ground truth, from one loaded scene.

    Deterministic for a seed. ``max_depth`` is the longest path (vertices), ``rr_depth`` the
    depth after which Russian roulette may end paths. ``shape_slots``: pad the scene to this
    many meshes (the most a run's scenes have) so all of them share one compiled kernel;
    0 rounds up to a multiple of 8. ``caustics``: in the JIT variants, trace light through glass
    physically instead of the default transparent shadows (:mod:`transgrasp.synth.integrator`); the
    scalar fallback always traces it physically. ``backdrop_indirect``: let paths go on bouncing in the
    room (pieces with ``backdrop``) after a non-specular bounce; by default they end there.
    """
    import mitsuba as mi

    spp_grid(spp)  # validates spp
    variant = str(mi.variant())
    gc.collect()  # free the previous scene's plugins now: live instances are part of the kernel's call tables
    scene = _load_scene(pieces, intrinsics, T_world_cam, lighting=lighting, spp=spp, variant=variant,
                        shape_slots=shape_slots)
    W, H = intrinsics.width, intrinsics.height
    if _is_jit(variant):
        import drjit as dr

        from transgrasp.synth.integrator import interface_tables, render_radiance

        interfaces = {p.name: _interface_entry(p) for p in pieces if _is_interface(p)}
        if not backdrop_indirect:  # eta < 0 marks a backdrop shape for the integrator
            interfaces.update({p.name: (-1.0, np.zeros(3), 0.0) for p in pieces if p.backdrop and not _is_interface(p)})
        eta, sigma, alpha = interface_tables(scene, interfaces)
        with dr.scoped_set_flag(dr.JitFlag.PacketOps, False):  # see the kernel-reuse note
            rgb = render_radiance(scene, _sensor(scene, "sensor_rgb"), eta, sigma, width=W, height=H, spp=spp,
                                  seed=seed, max_depth=max_depth, rr_depth=rr_depth, alpha=alpha, caustics=caustics)
    else:
        sx, sy = spp_grid(spp)
        integrator = mi.load_dict({"type": "volpath" if any(p.medium is not None for p in pieces) else "path",
                                   "max_depth": int(max_depth), "rr_depth": int(rr_depth)})
        rendered = mi.render(scene, sensor=_sensor(scene, "sensor_rgb"), integrator=integrator, spp=1,
                             seed=int(seed) & 0x7FFFFFFF)  # type: ignore[arg-type]
        img = np.nan_to_num(np.array(rendered, dtype=np.float32)[..., :3], nan=0.0, posinf=0.0, neginf=0.0)
        rgb = img.reshape(H, sy, W, sx, 3).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)
    gt = _ground_truth(scene, pieces, intrinsics, T_world_cam) if pieces else _empty_ground_truth(intrinsics)
    return rgb, gt


def render_rgb_linear(
    pieces: list[RenderPiece],
    lighting: Lighting,
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
    *,
    spp: int = 64,
    seed: int = 0,
    max_depth: int = 12,
    rr_depth: int = 5,
) -> np.ndarray:
    """Path-traced linear RGB radiance, (H, W, 3) float32 (deterministic for a seed); see :func:`render_views`."""
    return render_views(pieces, lighting, intrinsics, T_world_cam, spp=spp, seed=seed, max_depth=max_depth,
                        rr_depth=rr_depth)[0]


def render_ground_truth(
    pieces: list[RenderPiece],
    intrinsics: CameraIntrinsics,
    T_world_cam: RigidTransform,
) -> GroundTruth:
    """AOV pass at pixel centres: planar depth, camera-frame normals and object ids."""
    if not pieces:
        return _empty_ground_truth(intrinsics)
    scene = _load_scene(pieces, intrinsics, T_world_cam, lighting=None)
    return _ground_truth(scene, pieces, intrinsics, T_world_cam)
