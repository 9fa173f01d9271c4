"""Bench scenes: table, wall, distractors, labware vessels, lights and camera.

A :class:`BenchScene` is plain data — objects with poses and render pieces, lighting and
camera — sampled by :func:`sample_scene` from a generator and a config, placed physically
by MuJoCo settling (:mod:`transgrasp.sim`). The renderer and the sensor read it; the
dataset writer records it in ``meta.json``.

Convention
----------
World frame: table top z = 0, +z up, metres. ``T_world_obj`` maps an object's frame
(labware: origin at the outer bottom centre, +z along the axis) to the world.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import trimesh

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.synth.camera import sample_eye_in_hand_pose
from transgrasp.synth.config import SceneConfig
from transgrasp.synth.render import Lighting, RenderPiece
from transgrasp.synth.textures import make_texture

__all__ = [
    "LIQUID_KINDS",
    "BenchScene",
    "SceneObject",
    "bsdf_capacity",
    "holds_liquid_lying",
    "level_liquids",
    "piece_capacity",
    "place_objects",
    "sample_lighting",
    "sample_scene",
    "scene_pieces",
    "vessel_pieces",
    "world_pieces",
]

LIQUID_KINDS = ("none", "clear", "tinted", "opaque")

AIR_IOR = 1.000277
WATER_IOR = 1.33
#: Glass IOR on the far side of an opaque liquid's coating. Mitsuba's ``plastic`` compiles its IOR
#: into the kernel, so a per-vessel value would cost a kernel per scene; the highlight barely changes.
NOMINAL_GLASS_IOR = 1.5
#: Distance (m) a face centroid is pushed along its normal to ask which side it faces.
_PROBE_M = 2e-4


@dataclass
class SceneObject:
    """An object on the bench, as the dataset records it.

    Attributes:
        object_id: instance id (>= 1) in ``instances.png`` and the COCO annotations.
        category: vessel kind (``"beaker"``, ...) or ``"distractor"``.
        name: catalogue name (``"beaker_100ml"``) or distractor kind (``"box"``).
        dims: dimensions in metres.
        fill_fraction: liquid fill as the fraction of the vessel's capacity (0 for distractors).
        liquid: ``{"kind", "rgb", "ior", "sigma_a_per_m"}`` or None.
        T_world_obj: pose, ``obj`` -> ``world``.
        mass_kg: total mass (glass + liquid).
        com_obj: (3,) centre of mass in the object frame, metres.
        transparent: glass vessel (True) or opaque distractor (False).
        pieces_obj: render pieces with vertices in the object frame.
        sim_body: MuJoCo body for settling (``transgrasp.sim.SimBody``).
        upright: stands on its base (False: lying on its side).
        extra: JSON-safe additions for ``meta.json`` (e.g. the vessel's ``to_dict``).
        vessel: the :class:`transgrasp.labware.Vessel` (None for distractors); not recorded.
    """

    object_id: int
    category: str
    name: str
    dims: dict[str, float]
    fill_fraction: float
    liquid: dict[str, Any] | None
    T_world_obj: RigidTransform
    mass_kg: float
    com_obj: np.ndarray
    transparent: bool
    pieces_obj: list[RenderPiece]
    sim_body: Any
    upright: bool = True
    extra: dict[str, Any] = field(default_factory=dict)
    vessel: Any = None

    def to_meta(self) -> dict[str, Any]:
        return {
            "id": int(self.object_id),
            "type": self.category,
            "catalogue_name": self.name,
            "dims": {k: float(v) for k, v in self.dims.items()},
            "fill_fraction": float(self.fill_fraction),
            "liquid": None if self.liquid is None else {k: _jsonable(v) for k, v in self.liquid.items()},
            "T_world_obj": self.T_world_obj.matrix.tolist(),
            "mass_kg": float(self.mass_kg),
            "com_obj": [float(x) for x in self.com_obj],
            "transparent": bool(self.transparent),
            "upright": bool(self.upright),
            **self.extra,
        }


@dataclass
class BenchScene:
    """Everything needed to render one sample.

    Attributes:
        objects: vessels and distractors (ids 1..N).
        background: table (and wall) pieces in the world frame, object id 0.
        lighting: environment and area lights.
        intrinsics: camera intrinsics.
        T_world_cam: camera pose.
        record: JSON-safe description of the random choices (textures, lights, ...).
    """

    objects: list[SceneObject]
    background: list[RenderPiece]
    lighting: Lighting
    intrinsics: CameraIntrinsics
    T_world_cam: RigidTransform
    record: dict[str, Any]


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [float(x) for x in v.ravel()]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


# ------------------------------------------------------------------ vessels
def _smooth(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Split vertices at creases sharper than 30° and give them averaged normals (smooth glass)."""
    return trimesh.graph.smooth_shade(mesh, angle=np.radians(30.0))


def _piece(name: str, object_id: int, mesh: trimesh.Trimesh, bsdf: dict[str, Any], *, flip: bool = False,
           smooth: bool = True, **kwargs: Any) -> RenderPiece:
    if flip:
        mesh = mesh.copy()
        mesh.faces = mesh.faces[:, ::-1]
    m = _smooth(mesh) if smooth else mesh
    normals = np.asarray(m.vertex_normals, dtype=np.float64) if smooth else None
    return RenderPiece(name=name, object_id=object_id, vertices_world=np.asarray(m.vertices, dtype=np.float64),
                       faces=np.asarray(m.faces, dtype=np.int64), bsdf=bsdf, vertex_normals=normals, **kwargs)


def _slice(mesh: trimesh.Trimesh, up: np.ndarray, s: float, keep_below: bool) -> trimesh.Trimesh:
    """The part of ``mesh`` below (or above) the plane ``x · up = s``, triangles split at the plane, no cap."""
    from trimesh.intersections import slice_faces_plane

    up = np.asarray(up, dtype=np.float64)
    v, f = slice_faces_plane(np.asarray(mesh.vertices), np.asarray(mesh.faces),
                             plane_normal=-up if keep_below else up, plane_origin=up * s)[:2]
    return trimesh.Trimesh(v, f, process=True)


def _submesh(mesh: trimesh.Trimesh, keep: np.ndarray) -> trimesh.Trimesh:
    out = mesh.submesh([np.nonzero(keep)[0]], append=True)
    if not isinstance(out, trimesh.Trimesh):
        raise InputError("internal: submesh did not return one mesh")
    return out


def _concat(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    out = trimesh.util.concatenate(meshes)
    if not isinstance(out, trimesh.Trimesh):
        raise InputError("internal: concatenating meshes did not give one mesh")
    return out


def _in_cavity(vessel: Any, points_obj: np.ndarray) -> np.ndarray:
    """True where object-frame points lie inside the vessel's cavity (solid of revolution about z)."""
    r = np.hypot(points_obj[:, 0], points_obj[:, 1])
    z = points_obj[:, 2]
    inside_z = (z > vessel.inner_bottom_m) & (z < vessel.rim_height_m)
    return inside_z & (r < np.asarray(vessel.inner_radius_at(z), dtype=np.float64))


def vessel_pieces(vessel: Any, object_id: int, fill: float, glass_ior: float, liquid: dict[str, Any] | None,
                  level: tuple[trimesh.Trimesh, np.ndarray, float] | None = None) -> list[RenderPiece]:
    """Render pieces of a vessel (object frame): glass/air, liquid/glass and liquid/air interfaces.

    The glass mesh is cut at the liquid's free-surface plane; glass faces below it that face
    the cavity (a probe point just off the face along its normal lies in the cavity) are
    the wetted wall and are replaced by the liquid mesh's own side and bottom, whose
    normals point out of the liquid into the glass (``int_ior`` 1.33, ``ext_ior`` glass).
    The liquid's faces in the plane, facing up, are the free surface (liquid/air).

    ``level``: ``(liquid mesh, up_obj, s)`` for a vessel that is not upright (see
    :mod:`transgrasp.synth.liquid`); None: upright, ``vessel.liquid_mesh(fill)``.
    """
    glass = vessel.glass_mesh().copy()
    air_glass = {"type": "dielectric", "int_ior": float(glass_ior), "ext_ior": AIR_IOR}
    name = f"obj{object_id}"
    if liquid is None or fill <= 0:
        return [_piece(f"{name}_glass", object_id, glass, air_glass, see_through=True)]
    if level is None:
        liquid_mesh = vessel.liquid_mesh(fill)
        up, h = np.array([0.0, 0.0, 1.0]), float(liquid_mesh.vertices[:, 2].max())
    else:
        liquid_mesh, up, h = level[0], np.asarray(level[1], dtype=np.float64), float(level[2])
    below = _slice(glass, up, h, keep_below=True)
    above = _slice(glass, up, h, keep_below=False)
    probe = below.triangles_center + _PROBE_M * below.face_normals
    wet = _in_cavity(vessel, probe)
    dry_below = _submesh(below, ~wet) if (~wet).any() else None
    dry = _concat([m for m in (above, dry_below) if m is not None and len(m.faces)])
    lfaces_up = (liquid_mesh.face_normals @ up > 0.99) & (liquid_mesh.triangles_center @ up > h - 1e-5)
    free = _submesh(liquid_mesh, lfaces_up)
    wall = _submesh(liquid_mesh, ~lfaces_up)
    opaque = liquid["kind"] == "opaque"
    rgb = np.asarray(liquid["rgb"], dtype=np.float64)
    if opaque:
        wet_bsdf = {"type": "plastic", "int_ior": WATER_IOR, "ext_ior": NOMINAL_GLASS_IOR, "diffuse_reflectance": rgb}
        free_bsdf = {"type": "plastic", "int_ior": WATER_IOR, "ext_ior": AIR_IOR, "diffuse_reflectance": rgb}
        medium = None
    else:
        wet_bsdf = {"type": "dielectric", "int_ior": WATER_IOR, "ext_ior": float(glass_ior)}
        free_bsdf = {"type": "dielectric", "int_ior": WATER_IOR, "ext_ior": AIR_IOR}
        sigma = np.asarray(liquid.get("sigma_a_per_m", (0.0, 0.0, 0.0)), dtype=np.float64)
        medium = {"sigma_a_per_m": sigma} if sigma.max() > 0 else None
    return [
        _piece(f"{name}_glass", object_id, dry, air_glass, see_through=True),
        _piece(f"{name}_wet", object_id, wall, wet_bsdf, medium=medium, see_through=not opaque),
        _piece(f"{name}_free", object_id, free, free_bsdf, medium=medium, see_through=not opaque, smooth=False),
    ]


def _sample_liquid(rng: np.random.Generator, cfg: SceneConfig) -> dict[str, Any] | None:
    kinds = [k for k in LIQUID_KINDS if cfg.liquid_weights.get(k, 0.0) > 0]
    w = np.array([cfg.liquid_weights[k] for k in kinds], dtype=np.float64)
    kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
    if kind == "none":
        return None
    if kind == "clear":
        return {"kind": "clear", "rgb": [1.0, 1.0, 1.0], "ior": WATER_IOR, "sigma_a_per_m": [0.0, 0.0, 0.0]}
    hue = rng.uniform(0.05, 0.95, 3)
    if kind == "tinted":  # Beer–Lambert: transmittance over 5 cm = hue
        sigma = -np.log(np.clip(hue, 0.05, 0.98)) / 0.05
        return {"kind": "tinted", "rgb": hue.tolist(), "ior": WATER_IOR, "sigma_a_per_m": sigma.tolist()}
    return {"kind": "opaque", "rgb": hue.tolist(), "ior": WATER_IOR, "sigma_a_per_m": [0.0, 0.0, 0.0]}


#: Settling uses labware's default collision resolution (20 sectors, 0.3 mm wall bands), finer than the twin's
#: trial default (12 sectors, 1 mm); kept so that every generated sample keeps its bytes.
SETTLE_SECTORS = 20
SETTLE_TOL_M = 3e-4


#: Margin (m) between a lying vessel's free surface and the lowest point of its mouth.
_SPILL_MARGIN_M = 1e-3


def holds_liquid_lying(vessel: Any) -> bool:
    """Whether a vessel may hold liquid lying on its side: the narrow-necked kinds.

    The catalogue models no closures (caps, stoppers), so a lying vessel is open and holds
    liquid only below the lowest point of its mouth. For a neck much narrower than the body
    (Erlenmeyer, reagent bottle, volumetric flask) that is a real volume; for a beaker,
    cylinder or test tube, whose mouth is as wide as the body, it is none.
    """
    return "neck_outer_diameter_m" in vessel.dims


def _mouth_spill_level(vessel: Any, up_obj: np.ndarray) -> float:
    """Plane offset (along ``up_obj``) of the lowest point of the vessel's mouth, less the margin."""
    from transgrasp.synth.liquid import spill_level

    r_mouth, z_rim = (float(x) for x in vessel.inner_profile[-1])
    return spill_level(np.array([0.0, 0.0, z_rim]), np.array([0.0, 0.0, 1.0]), r_mouth, up_obj) - _SPILL_MARGIN_M


def _spill_free_fill(vessel: Any, up_obj: np.ndarray) -> float:
    """Largest fill (fraction of capacity) an open vessel holds with the world's up ``up_obj`` in its frame."""
    from transgrasp.synth.liquid import volume_below

    volume = volume_below(vessel.cavity_mesh(), up_obj, _mouth_spill_level(vessel, up_obj))
    return float(np.clip(volume / vessel.capacity_m3, 0.0, 1.0))


def _level_liquid(vessel: Any, fill: float, up_obj: np.ndarray) -> tuple[float, tuple[Any, np.ndarray, float] | None]:
    """Liquid of a non-upright vessel: the fill it keeps (spilling what is above its mouth) and the level."""
    from transgrasp.synth.liquid import tilted_liquid_mesh

    fill = min(float(fill), _spill_free_fill(vessel, up_obj))
    if fill <= 0.01:
        return 0.0, None
    mesh, s = tilted_liquid_mesh(vessel.cavity_mesh(), up_obj, fill * vessel.capacity_m3)
    return fill, (mesh, np.asarray(up_obj, dtype=np.float64) / np.linalg.norm(up_obj), s)


def _mass_with(vessel: Any, fill: float, liquid_mesh: trimesh.Trimesh | None) -> Any:
    """Glass plus a rigid liquid of the given shape (upright: ``vessel.mass_properties(fill)``)."""
    from transgrasp.labware.vessel import MassProperties, combine_mass_properties

    if liquid_mesh is None:
        return vessel.mass_properties(fill)
    glass = vessel.mass_properties(0.0)
    rho = 1000.0  # water, as Vessel.mass_properties
    liquid = (float(liquid_mesh.volume) * rho, np.asarray(liquid_mesh.center_mass, dtype=np.float64),
              np.asarray(liquid_mesh.moment_inertia, dtype=np.float64) * rho)
    mass, com, inertia = combine_mass_properties([(glass.mass_kg, glass.com_m, glass.inertia_kg_m2), liquid])
    return MassProperties(mass, com, inertia, glass.mass_kg, liquid[0])


def _vessel_object(rng: np.random.Generator, cfg: SceneConfig, object_id: int, upright: bool) -> SceneObject:
    from transgrasp.labware import catalogue, make_vessel

    names = list(cfg.vessel_names) if cfg.vessel_names else sorted(catalogue())
    name = names[int(rng.integers(len(names)))]
    vessel = make_vessel(name, rng=int(rng.integers(2**31)))
    liquid = _sample_liquid(rng, cfg) if upright or holds_liquid_lying(vessel) else None
    fill = float(rng.uniform(*cfg.fill_range)) if liquid is not None else 0.0
    level = None
    if liquid is not None and not upright:
        # laid down by place_objects with its axis along world x: the world's up is -x in the object frame
        fill, level = _level_liquid(vessel, fill, _LYING_UP_OBJ)
    if fill <= 0.01:
        liquid, fill, level = None, 0.0, None
    glass_ior = float(rng.uniform(*cfg.glass_ior_range))
    mp = _mass_with(vessel, fill, None if level is None else level[0])
    pieces = vessel_pieces(vessel, object_id, fill, glass_ior, liquid, level)
    T0 = RigidTransform(np.eye(3), np.zeros(3), from_frame="obj", to_frame="world")
    from transgrasp.sim.labware_adapter import vessel_to_body

    body = vessel_to_body(vessel, object_id=object_id, fill_fraction=fill, T_world_obj=T0, name=name,
                          sectors=SETTLE_SECTORS, tol_m=SETTLE_TOL_M, mass=None if level is None else mp)
    if liquid is not None:
        liquid = {**liquid, "ior": WATER_IOR}
    return SceneObject(
        object_id=object_id, category=vessel.kind, name=name, dims=dict(vessel.dims), fill_fraction=fill,
        liquid=liquid, T_world_obj=T0, mass_kg=float(mp.mass_kg), com_obj=np.asarray(mp.com_m, dtype=np.float64),
        transparent=True, pieces_obj=pieces, sim_body=body, upright=upright,
        extra={"glass_ior": glass_ior, "vessel": vessel.to_dict(),
               "rim_height_m": float(vessel.rim_height_m), "max_outer_radius_m": float(vessel.max_outer_radius_m)},
        vessel=vessel,
    )


def level_liquids(objects: list[SceneObject]) -> list[SceneObject]:
    """Re-level the liquid of every vessel that is not upright at its final pose (after settling).

    The free surface is horizontal in the world: the liquid is the cavity below the plane
    normal to ``R_world_obj^T e_z`` holding the same volume, less what would spill over the
    mouth at that pose. Pieces, fill fraction, mass and centre of mass are updated.
    """
    out = []
    for obj in objects:
        if obj.vessel is None or obj.upright or obj.liquid is None:
            out.append(obj)
            continue
        up_obj = obj.T_world_obj.rotation.T @ np.array([0.0, 0.0, 1.0])
        fill, level = _level_liquid(obj.vessel, obj.fill_fraction, up_obj)
        liquid = obj.liquid if level is not None else None
        mp = _mass_with(obj.vessel, fill, None if level is None else level[0])
        pieces = vessel_pieces(obj.vessel, obj.object_id, fill, float(obj.extra["glass_ior"]), liquid, level)
        out.append(replace(obj, fill_fraction=fill, liquid=liquid, pieces_obj=pieces, mass_kg=float(mp.mass_kg),
                           com_obj=np.asarray(mp.com_m, dtype=np.float64)))
    return out


# --------------------------------------------------------------- distractors
DISTRACTOR_KINDS = ("box", "bottle", "tool")
#: Linear RGB reflectance of aluminium at normal incidence (the tool shaft).
ALUMINIUM_RGB = np.array([0.91, 0.92, 0.92])


def _coated(base: Any, alpha: float, metallic: float = 0.0) -> dict[str, Any]:
    """Disney ``principled`` BSDF: rough dielectric coat over a diffuse base (metallic 0) or a rough metal.

    ``alpha`` is the GGX roughness (principled ``roughness = sqrt(alpha)``). Used instead of
    ``roughplastic``, whose constructor integrates its coating tables (~70 ms a surface) and
    whose IOR is compiled into the kernel; ``specular`` 0.5 is an IOR of 1.5.
    """
    return {"type": "principled", "base_color": base, "roughness": float(np.sqrt(alpha)), "metallic": float(metallic)}



def _distractor_object(rng: np.random.Generator, object_id: int) -> SceneObject:
    from transgrasp.sim import ConvexPiece, SimBody

    kind = DISTRACTOR_KINDS[int(rng.integers(len(DISTRACTOR_KINDS)))]
    colour = rng.uniform(0.05, 0.9, 3)
    plastic = _coated(colour, float(rng.uniform(0.05, 0.4)))
    parts: list[tuple[trimesh.Trimesh, dict[str, Any]]] = []
    if kind == "box":
        ext = rng.uniform([0.03, 0.03, 0.02], [0.12, 0.10, 0.10])
        m = trimesh.creation.box(ext)
        m.apply_translation([0, 0, ext[2] / 2])
        parts.append((m, plastic))
        dims = {"x_m": ext[0], "y_m": ext[1], "z_m": ext[2]}
        density = 300.0  # cardboard box with contents
    elif kind == "bottle":
        r, h = rng.uniform(0.02, 0.04), rng.uniform(0.08, 0.2)
        body = trimesh.creation.cylinder(radius=r, height=h, sections=32)
        body.apply_translation([0, 0, h / 2])
        neck = trimesh.creation.cylinder(radius=r * 0.4, height=0.25 * h, sections=24)
        neck.apply_translation([0, 0, h + 0.125 * h])
        parts += [(body, plastic), (neck, _coated(rng.uniform(0.05, 0.9, 3), 0.2))]
        dims = {"radius_m": r, "height_m": h * 1.25}
        density = 600.0
    else:  # a screwdriver-like tool lying on the bench: handle + metal shaft along x
        hr, hl, sl = rng.uniform(0.01, 0.016), rng.uniform(0.08, 0.12), rng.uniform(0.06, 0.12)
        handle = trimesh.creation.cylinder(radius=hr, height=hl, sections=20)
        handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        handle.apply_translation([-hl / 2, 0, hr])
        shaft = trimesh.creation.cylinder(radius=0.003, height=sl, sections=12)
        shaft.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        shaft.apply_translation([sl / 2, 0, hr])
        metal = _coated(ALUMINIUM_RGB, float(rng.uniform(0.05, 0.3)), metallic=1.0)
        parts += [(handle, plastic), (shaft, metal)]
        dims = {"handle_radius_m": hr, "length_m": hl + sl}
        density = 900.0
    mesh = _concat([p[0] for p in parts])
    volume = float(sum(p[0].volume for p in parts))
    mass = max(density * volume, 0.01)
    com = np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid, dtype=np.float64)
    inertia = np.sum([p[0].moment_inertia * density for p in parts], axis=0)
    T0 = RigidTransform(np.eye(3), np.zeros(3), from_frame="obj", to_frame="world")
    convex = tuple(ConvexPiece(np.asarray(p[0].vertices, dtype=np.float64), name=f"part{i}")
                   for i, p in enumerate(parts))
    body = SimBody(name=f"distractor_{kind}", object_id=object_id, pieces=convex, mass_kg=mass, com_obj=com,
                   inertia_obj=_spd(inertia, mass), T_world_obj=T0)
    pieces = [_piece(f"obj{object_id}_part{i}", object_id, p[0], p[1], smooth=False) for i, p in enumerate(parts)]
    return SceneObject(object_id=object_id, category="distractor", name=kind,
                       dims={k: float(v) for k, v in dims.items()},
                       fill_fraction=0.0, liquid=None, T_world_obj=T0, mass_kg=mass, com_obj=com, transparent=False,
                       pieces_obj=pieces, sim_body=body, upright=True)


def bsdf_capacity(cfg: SceneConfig) -> list[dict[str, Any]]:
    """One BSDF spec per instance the largest scene of ``cfg`` can need (for ``render.reserve_bsdfs``).

    Values are placeholders; what matters is each spec's kind and which of its parameters are
    textures, colours or numbers.
    """
    tex = {"texture": np.full((cfg.texture_size, cfg.texture_size, 3), 0.5, dtype=np.float32)}
    grey = np.array([0.5, 0.45, 0.4])  # unequal channels: an RGB colour, as real draws are (equal ones load as grey)
    n_vessels = max(1, int(cfg.clutter_vessels[1]))
    n_parts = 2 * max(0, int(cfg.clutter_distractors[1]))  # a distractor has at most two parts
    return ([_coated(tex, 0.2)] * 2 + [{"type": "diffuse", "reflectance": tex}]
            + [_coated(grey, 0.2)] * n_parts
            + [{"type": "plastic", "int_ior": WATER_IOR, "ext_ior": NOMINAL_GLASS_IOR, "diffuse_reflectance": grey},
               {"type": "plastic", "int_ior": WATER_IOR, "ext_ior": AIR_IOR, "diffuse_reflectance": grey}] * n_vessels)


def piece_capacity(cfg: SceneConfig) -> int:
    """Most render pieces a scene of ``cfg`` can have: table, wall, 3 per vessel, 2 per distractor."""
    return 2 + 3 * max(1, int(cfg.clutter_vessels[1])) + 2 * max(0, int(cfg.clutter_distractors[1]))


def _spd(inertia: np.ndarray, mass: float) -> np.ndarray:
    """Symmetrise an inertia tensor (trimesh's about the origin is fine for settling) and floor its eigenvalues."""
    inertia = 0.5 * (inertia + inertia.T)
    w, V = np.linalg.eigh(inertia)
    w = np.maximum(w, 1e-7 * mass)
    return (V * w) @ V.T


# ------------------------------------------------------------------ placing
def _all_vertices(obj: SceneObject) -> np.ndarray:
    """Render and collision vertices of an object (object frame)."""
    parts = [p.vertices_world for p in obj.pieces_obj] + [p.vertices_obj for p in obj.sim_body.pieces]
    return np.concatenate(parts)


def _lying_rotation() -> np.ndarray:
    """Rotation laying an object on its side (its axis along world x); the world's up is then -x in "obj"."""
    return axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.pi / 2)


_LYING_UP_OBJ = np.array([-1.0, 0.0, 0.0])


def place_objects(rng: np.random.Generator, objects: list[SceneObject], spread_m: float,
                  settle_seconds: float, timings: dict[str, float] | None = None) -> list[SceneObject]:
    """Random non-overlapping poses on the table, then MuJoCo settling (``transgrasp.sim.settle``).

    Footprints are discs (lying objects: their bounding disc on the table); positions are
    drawn in a disc of radius ``spread_m`` and rejected on overlap, 2 mm apart at least.
    Settling starts 1 mm above the table and returns the resting poses; a body that rolled
    off the bench is dropped from the scene.
    """
    from transgrasp.sim import settle

    placed: list[tuple[np.ndarray, float]] = []
    posed: list[SceneObject] = []
    for obj in objects:
        yaw = axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), rng.uniform(0, 2 * np.pi))
        R = yaw if obj.upright else yaw @ _lying_rotation()
        v = _all_vertices(obj) @ R.T
        centre = 0.5 * (v[:, :2].min(axis=0) + v[:, :2].max(axis=0))
        radius = float(np.linalg.norm(v[:, :2] - centre, axis=1).max())
        lift = float(-v[:, 2].min())
        for _attempt in range(60):
            xy = rng.uniform(-1, 1, 2) * spread_m
            if np.hypot(*xy) > spread_m:
                continue
            if all(np.hypot(*(xy - c)) > radius + r + 0.002 for c, r in placed):
                break
        else:
            continue  # no room left on the bench for this one
        placed.append((xy, radius))
        T = RigidTransform(R, np.array([xy[0] - centre[0], xy[1] - centre[1], lift + 0.001]), from_frame="obj",
                           to_frame="world")
        posed.append(replace(obj, T_world_obj=T, sim_body=obj.sim_body.with_pose(T)))
    if not posed:
        return posed
    if settle_seconds > 0:
        t0 = time.perf_counter()
        result = settle([o.sim_body for o in posed], seconds=settle_seconds)
        if timings is not None:
            timings["settle_s"] = time.perf_counter() - t0
        posed = [replace(o, T_world_obj=T, sim_body=o.sim_body.with_pose(T))
                 for o, T, on in zip(posed, result.poses, result.on_table) if on and T.translation[2] > -0.01]
    return posed


# --------------------------------------------------------------- background
def _quad(corners: np.ndarray, uv_repeat: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [uv_repeat[0], 0], [uv_repeat[0], uv_repeat[1]], [0, uv_repeat[1]]], dtype=np.float64)
    return corners, faces, uv


def _surface_bsdf(rng: np.random.Generator, kind: str, size: int) -> dict[str, Any]:
    tex = make_texture(kind, rng, size)
    if kind == "cloth":
        return {"type": "diffuse", "reflectance": {"texture": tex}}
    return _coated({"texture": tex}, float(rng.uniform(0.08, 0.5)))


def world_pieces(rng: np.random.Generator, cfg: SceneConfig, T_world_cam: RigidTransform, target: np.ndarray
                 ) -> tuple[list[RenderPiece], dict[str, Any]]:
    """Table (and maybe a back wall behind the objects as seen from the camera), id 0."""
    kinds = list(cfg.table_textures)
    table_kind = kinds[int(rng.integers(len(kinds)))]
    half = cfg.table_half_size_m
    repeat = float(rng.uniform(1.0, 4.0)) * half
    corners = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    v, f, uv = _quad(corners, (repeat, repeat))
    pieces = [RenderPiece("table", 0, v, f, _surface_bsdf(rng, table_kind, cfg.texture_size), uv=uv)]
    record: dict[str, Any] = {"table_texture": table_kind, "table_texture_repeats": repeat, "wall": None}
    if rng.random() < cfg.wall_probability:
        view = target - T_world_cam.translation
        d = np.array([view[0], view[1], 0.0])
        d /= max(np.linalg.norm(d), 1e-9)
        dist = float(rng.uniform(0.3, 0.7))
        centre = target[:2] + d[:2] * dist
        side = np.array([-d[1], d[0], 0.0]) * half
        base = np.array([centre[0], centre[1], 0.0])
        height = 1.2
        corners = np.array([base - side, base + side, base + side + [0, 0, height], base - side + [0, 0, height]])
        normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
        if normal @ (T_world_cam.translation - base) < 0:  # BSDFs are one-sided: face the camera
            corners = corners[[1, 0, 3, 2]]
        wall_kind = ("plain", "printed", "tiles")[int(rng.integers(3))]
        v, f, uv = _quad(corners, (2.0 * half / 0.5, height / 0.5))
        pieces.append(RenderPiece("wall", 0, v, f, _surface_bsdf(rng, wall_kind, cfg.texture_size), uv=uv))
        record["wall"] = {"texture": wall_kind, "distance_m": dist}
    return pieces, record


def _blackbody_rgb(kelvin: float) -> np.ndarray:
    """Approximate linear-RGB colour of a light at a colour temperature (Tanner Helland's fit), max 1."""
    t = kelvin / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    srgb = np.clip(np.array([r, g, b]) / 255.0, 0, 1)
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return lin / lin.max()


def sample_lighting(rng: np.random.Generator, cfg: SceneConfig, target: np.ndarray) -> tuple[Lighting, dict[str, Any]]:
    """A room environment (bright ceiling, lamp strips, darker floor) plus 1–2 large ceiling panels.

    Large panels (0.4–1.2 m) keep fireflies down; the environment gives the glass something
    to refract and reflect everywhere.
    """
    h, w = 32, 64
    theta = (np.arange(h) + 0.5) / h * np.pi  # 0 = zenith (world +z after the envmap rotation)
    kelvin_env = float(rng.uniform(*cfg.light_kelvin_range))
    tint = _blackbody_rgb(kelvin_env)
    sky = (0.25 + 0.75 * np.clip(np.cos(theta), 0, 1))[:, None, None] * np.ones((1, w, 3))
    sky[theta > np.pi / 2] *= 0.15
    for _ in range(int(rng.integers(2, 6))):  # lamp strips and windows on the ceiling/walls
        r0, c0 = int(rng.integers(0, h // 2)), int(rng.integers(0, w))
        sky[r0 : r0 + int(rng.integers(1, 4)), c0 : c0 + int(rng.integers(2, 10))] += rng.uniform(2, 8)
    env = (sky * tint).astype(np.float32)
    env_scale = float(rng.uniform(*cfg.env_scale_range))
    panels = []
    record_panels = []
    for _ in range(int(rng.integers(1, 3))):
        size = rng.uniform(0.4, 1.2, 2)
        height = rng.uniform(0.9, 1.8)
        off = rng.uniform(-0.8, 0.8, 2)
        kelvin = float(rng.uniform(*cfg.light_kelvin_range))
        power = float(rng.uniform(*cfg.panel_radiance_range))
        T = np.eye(4)
        T[:3, 3] = [target[0] + off[0], target[1] + off[1], height]
        panels.append((T, (float(size[0] / 2), float(size[1] / 2)), _blackbody_rgb(kelvin) * power))
        record_panels.append({"centre_m": T[:3, 3].tolist(), "size_m": size.tolist(), "kelvin": kelvin,
                              "radiance": power})
    return Lighting(env, env_scale, panels), {"env_kelvin": kelvin_env, "env_scale": env_scale, "panels": record_panels}


# ------------------------------------------------------------------ sampling
def sample_scene(rng: np.random.Generator, cfg: SceneConfig, scenario: str, intrinsics: CameraIntrinsics,
                 timings: dict[str, float] | None = None) -> BenchScene:
    """One random bench scene for ``scenario`` (``"single"``: one vessel; ``"clutter"``: 3–8 and distractors)."""
    if scenario == "single":
        n_vessels, n_distractors = 1, 0
    elif scenario == "clutter":
        n_vessels = int(rng.integers(cfg.clutter_vessels[0], cfg.clutter_vessels[1] + 1))
        n_distractors = int(rng.integers(cfg.clutter_distractors[0], cfg.clutter_distractors[1] + 1))
    else:
        raise InputError(f"unknown scenario {scenario!r}; use 'single' or 'clutter'")
    objects: list[SceneObject] = []
    for i in range(n_vessels):
        upright = scenario == "single" or rng.random() >= cfg.lying_probability
        objects.append(_vessel_object(rng, cfg, i + 1, upright))
    for j in range(n_distractors):
        objects.append(_distractor_object(rng, n_vessels + j + 1))
    spread = cfg.single_spread_m if scenario == "single" else cfg.clutter_spread_m
    objects = level_liquids(place_objects(rng, objects, spread, cfg.settle_seconds, timings))
    vessels = [o for o in objects if o.transparent] or objects
    target = np.mean([o.T_world_obj.translation for o in vessels], axis=0) if vessels else np.zeros(3)
    target = np.array([target[0], target[1], cfg.look_at_height_m])
    T_world_cam = sample_eye_in_hand_pose(rng, target, cfg.camera_distance_m, cfg.camera_elevation_deg)
    background, bg_record = world_pieces(rng, cfg, T_world_cam, target)
    lighting, light_record = sample_lighting(rng, cfg, target)
    record = {**bg_record, "lighting": light_record, "look_at_world": target.tolist()}
    return BenchScene(objects, background, lighting, intrinsics, T_world_cam, record)


def scene_pieces(scene: BenchScene, *, see_through: bool = False) -> list[RenderPiece]:
    """All pieces in the world frame; ``see_through=True`` drops what the IR projector passes through."""
    out = list(scene.background)
    for obj in scene.objects:
        T = obj.T_world_obj
        for p in obj.pieces_obj:
            if see_through and p.see_through:
                continue
            n = None if p.vertex_normals is None else T.apply_vectors(p.vertex_normals)
            out.append(replace(p, vertices_world=T.apply(p.vertices_world), vertex_normals=n))
    return out

