"""Glass vessels on the bench: liquid draws, render pieces (glass, wetted wall, free surface), mass and settling body.

A vessel lying on its side keeps liquid only below the lowest point of its mouth; its free surface is
levelled in the world after settling (:func:`level_liquids`, geometry in :mod:`transgrasp.synth.liquid`).
Its MuJoCo body comes from the one vessel builder, :func:`transgrasp.sim.labware_adapter.vessel_to_body`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import trimesh

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.config import SceneConfig
from transgrasp.synth.materials import AIR_IOR, NOMINAL_GLASS_IOR, WATER_IOR, coated
from transgrasp.synth.objects import SceneObject, concat_meshes, render_piece
from transgrasp.synth.placing import LYING_UP_OBJ
from transgrasp.synth.render import RenderPiece

__all__ = [
    "LIQUID_KINDS",
    "SETTLE_SECTORS",
    "SETTLE_TOL_M",
    "holds_liquid_lying",
    "level_liquids",
    "vessel_extras",
    "vessel_object",
    "vessel_pieces",
]

LIQUID_KINDS = ("none", "clear", "tinted", "opaque")
#: Distance (m) a face centroid is pushed along its normal to ask which side it faces.
_PROBE_M = 2e-4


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


def _in_cavity(vessel: Any, points_obj: np.ndarray) -> np.ndarray:
    """True where object-frame points lie inside the vessel's cavity (solid of revolution about z)."""
    r = np.hypot(points_obj[:, 0], points_obj[:, 1])
    z = points_obj[:, 2]
    inside_z = (z > vessel.inner_bottom_m) & (z < vessel.rim_height_m)
    return inside_z & (r < np.asarray(vessel.inner_radius_at(z), dtype=np.float64))


def vessel_pieces(vessel: Any, object_id: int, fill: float, glass_ior: float, liquid: dict[str, Any] | None,
                  level: tuple[trimesh.Trimesh, np.ndarray, float] | None = None, haze: float = 0.0
                  ) -> list[RenderPiece]:
    """Render pieces of a vessel (object frame): glass/air, liquid/glass and liquid/air interfaces.

    The glass mesh is cut at the liquid's free-surface plane; glass faces below it that face
    the cavity (a probe point just off the face along its normal lies in the cavity) are
    the wetted wall and are replaced by the liquid mesh's own side and bottom, whose
    normals point out of the liquid into the glass (``int_ior`` 1.33, ``ext_ior`` glass).
    The liquid's faces in the plane, facing up, are the free surface (liquid/air).

    ``level``: ``(liquid mesh, up_obj, s)`` for a vessel that is not upright (see
    :mod:`transgrasp.synth.liquid`); None: upright, ``vessel.liquid_mesh(fill)``. ``haze``: GGX
    roughness of the dry outer surface (clear plastics; 0 = smooth glass).
    """
    glass = vessel.glass_mesh().copy()
    air_glass: dict[str, Any] = {"type": "dielectric", "int_ior": float(glass_ior), "ext_ior": AIR_IOR}
    if haze > 0:
        air_glass["alpha"] = float(haze)
    name = f"obj{object_id}"
    if liquid is None or fill <= 0:
        return [render_piece(f"{name}_glass", object_id, glass, air_glass, see_through=True)]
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
    dry = concat_meshes([m for m in (above, dry_below) if m is not None and len(m.faces)])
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
        render_piece(f"{name}_glass", object_id, dry, air_glass, see_through=True),
        render_piece(f"{name}_wet", object_id, wall, wet_bsdf, medium=medium, see_through=not opaque),
        render_piece(f"{name}_free", object_id, free, free_bsdf, medium=medium, see_through=not opaque, smooth=False),
    ]


#: Names of the opaque extras' pieces end with these (kept when a lying vessel's liquid is re-levelled).
_EXTRA_SUFFIXES = ("_base", "_cap", "_marks")
#: Radial gap (m) between the glass and an opaque extra around it.
_GAP_M = 4e-4


def _ring(r_in: float, r_out: float, z0: float, z1: float) -> trimesh.Trimesh:
    m = trimesh.creation.annulus(r_min=r_in, r_max=r_out, height=z1 - z0, sections=48)
    m.apply_translation([0.0, 0.0, (z0 + z1) / 2])
    return m


def _marks(rng: np.random.Generator, vessel: Any) -> trimesh.Trimesh | None:
    """Printed graduation ticks: thin arcs just outside the glass, every few millimetres, longer every fifth."""
    z_lo, z_hi = 0.15 * vessel.rim_height_m, 0.85 * vessel.rim_height_m
    step = float(rng.uniform(0.004, 0.012))
    width = float(rng.uniform(0.15, 0.5))  # radians of a minor tick
    centre = float(rng.uniform(0, 2 * np.pi))
    ticks = []
    for k, z in enumerate(np.arange(z_lo, z_hi, step)):
        r = float(vessel.outer_radius_at(z)) + _GAP_M
        if r < 0.004:
            continue
        half = width * (1.0 if k % 5 else 2.0) / 2
        phi = np.linspace(centre - half, centre + half, 7)
        th = 7e-4
        ring = np.concatenate([np.stack([r * np.cos(phi), r * np.sin(phi), np.full(7, z + dz)], axis=1)
                               for dz in (-th / 2, th / 2)])
        faces = [[i, i + 1, i + 8] for i in range(6)] + [[i, i + 8, i + 7] for i in range(6)]
        ticks.append(trimesh.Trimesh(ring, np.asarray(faces), process=False))
    return concat_meshes(ticks) if ticks else None


def vessel_extras(rng: np.random.Generator, cfg: SceneConfig, vessel: Any, object_id: int
                  ) -> tuple[list[RenderPiece], dict[str, Any]]:
    """Opaque extras of a vessel (object frame): a coloured foot ring, a cap, printed graduation marks.

    The foot ring (the coloured base of lab containers) suits beakers, cylinders, bottles and flasks; a
    cap bottles, volumetric flasks and test tubes; marks beakers, cylinders and bottles. They belong to the
    vessel's instance and are not part of its settling body (they stand off the glass by 0.4 mm).
    """
    pieces: list[RenderPiece] = []
    record: dict[str, Any] = {}
    name = f"obj{object_id}"
    kind = vessel.kind
    # draws in a fixed order whatever applies, so one option does not shift another's stream
    u_base, u_cap, u_marks = rng.random(3)
    base_h = float(rng.uniform(*cfg.base_height_m))
    base_rgb, cap_rgb = rng.uniform(0.02, 0.85, 3), rng.uniform(0.02, 0.85, 3)
    ink = np.array([0.9, 0.9, 0.88]) if rng.random() < 0.5 else rng.uniform(0.0, 0.25, 3)
    cap_h = float(rng.uniform(0.01, 0.025))
    if u_base < cfg.base_probability and kind != "test_tube":
        zs = np.linspace(0.0, base_h, 6)
        r_in = float(np.max(vessel.outer_radius_at(zs))) + _GAP_M
        wall = float(rng.uniform(0.0015, 0.004))
        pieces.append(render_piece(f"{name}_base", object_id, _ring(r_in, r_in + wall, 5e-4, base_h),
                                   coated(base_rgb, float(rng.uniform(0.05, 0.4))), smooth=False))
        record["base"] = {"height_m": base_h, "rgb": base_rgb.tolist()}
    if u_cap < cfg.cap_probability and (kind == "test_tube" or "neck_outer_diameter_m" in vessel.dims
                                        or kind == "reagent_bottle"):
        r_rim = float(vessel.outer_radius_at(vessel.rim_height_m - 1e-4)) + _GAP_M
        z0 = vessel.rim_height_m - 0.6 * cap_h
        cap = trimesh.creation.cylinder(radius=r_rim + 0.0015, height=cap_h, sections=32)
        cap.apply_translation([0.0, 0.0, z0 + cap_h / 2])
        pieces.append(render_piece(f"{name}_cap", object_id, cap, coated(cap_rgb, float(rng.uniform(0.05, 0.4))),
                                   smooth=False))
        record["cap"] = {"height_m": cap_h, "rgb": cap_rgb.tolist()}
    if u_marks < cfg.graduation_probability and kind in ("beaker", "graduated_cylinder", "reagent_bottle"):
        marks = _marks(rng, vessel)
        if marks is not None:
            marks_bsdf = coated(ink + np.array([0.0, 1e-3, 2e-3]), 0.3)  # unequal channels: an RGB colour
            pieces.append(render_piece(f"{name}_marks", object_id, marks, marks_bsdf, smooth=False))
            record["graduations"] = {"rgb": ink.tolist()}
    return pieces, record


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


def vessel_object(rng: np.random.Generator, cfg: SceneConfig, object_id: int, upright: bool) -> SceneObject:
    """A random catalogue vessel (``cfg.vessel_names`` or all), its liquid, glass IOR, pieces and body, at the origin.

    A lying one (``upright=False``) has its liquid levelled for the pose
    :func:`~transgrasp.synth.placing.place_objects` lays it down in; :func:`level_liquids` re-levels it after settling.
    """
    from transgrasp.labware import catalogue, make_vessel

    names = list(cfg.vessel_names) if cfg.vessel_names else sorted(catalogue())
    name = names[int(rng.integers(len(names)))]
    vessel = make_vessel(name, rng=int(rng.integers(2**31)))
    liquid = _sample_liquid(rng, cfg) if upright or holds_liquid_lying(vessel) else None
    fill = float(rng.uniform(*cfg.fill_range)) if liquid is not None else 0.0
    level = None
    if liquid is not None and not upright:
        # laid down by place_objects with its axis along world x: the world's up is -x in the object frame
        fill, level = _level_liquid(vessel, fill, LYING_UP_OBJ)
    if fill <= 0.01:
        liquid, fill, level = None, 0.0, None
    plastic = bool(rng.random() < cfg.plastic_probability)
    glass_ior = float(rng.uniform(*(cfg.plastic_ior_range if plastic else cfg.glass_ior_range)))
    haze = float(rng.uniform(*cfg.plastic_haze_range)) if plastic else 0.0
    mp = _mass_with(vessel, fill, None if level is None else level[0])
    extras, extras_record = vessel_extras(rng, cfg, vessel, object_id)
    pieces = vessel_pieces(vessel, object_id, fill, glass_ior, liquid, level, haze) + extras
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
        extra={"glass_ior": glass_ior, "material": "plastic" if plastic else "glass", "haze_alpha": haze,
               "extras": extras_record, "vessel": vessel.to_dict(),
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
        extras = [p for p in obj.pieces_obj if p.name.endswith(_EXTRA_SUFFIXES)]
        pieces = vessel_pieces(obj.vessel, obj.object_id, fill, float(obj.extra["glass_ior"]), liquid, level,
                               float(obj.extra.get("haze_alpha", 0.0))) + extras
        out.append(replace(obj, fill_fraction=fill, liquid=liquid, pieces_obj=pieces, mass_kg=float(mp.mass_kg),
                           com_obj=np.asarray(mp.com_m, dtype=np.float64)))
    return out
