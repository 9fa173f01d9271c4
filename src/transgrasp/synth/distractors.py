"""Opaque distractors on the bench: boxes, plastic bottles and tools, with their render pieces and settling body."""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

from transgrasp.core.transform import RigidTransform
from transgrasp.synth.materials import coated
from transgrasp.synth.objects import SceneObject, concat_meshes, render_piece

__all__ = ["ALUMINIUM_RGB", "DISTRACTOR_KINDS", "distractor_object"]

DISTRACTOR_KINDS = ("box", "bottle", "tool")
#: Linear RGB reflectance of aluminium at normal incidence (the tool shaft).
ALUMINIUM_RGB = np.array([0.91, 0.92, 0.92])


def distractor_object(rng: np.random.Generator, object_id: int) -> SceneObject:
    """A random opaque distractor (box, bottle or tool): coated plastic or metal parts and a convex body per part."""
    from transgrasp.sim import ConvexPiece, SimBody

    kind = DISTRACTOR_KINDS[int(rng.integers(len(DISTRACTOR_KINDS)))]
    colour = rng.uniform(0.05, 0.9, 3)
    plastic = coated(colour, float(rng.uniform(0.05, 0.4)))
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
        parts += [(body, plastic), (neck, coated(rng.uniform(0.05, 0.9, 3), 0.2))]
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
        metal = coated(ALUMINIUM_RGB, float(rng.uniform(0.05, 0.3)), metallic=1.0)
        parts += [(handle, plastic), (shaft, metal)]
        dims = {"handle_radius_m": hr, "length_m": hl + sl}
        density = 900.0
    mesh = concat_meshes([p[0] for p in parts])
    volume = float(sum(p[0].volume for p in parts))
    mass = max(density * volume, 0.01)
    com = np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid, dtype=np.float64)
    inertia = np.sum([p[0].moment_inertia * density for p in parts], axis=0)
    T0 = RigidTransform(np.eye(3), np.zeros(3), from_frame="obj", to_frame="world")
    convex = tuple(ConvexPiece(np.asarray(p[0].vertices, dtype=np.float64), name=f"part{i}")
                   for i, p in enumerate(parts))
    body = SimBody(name=f"distractor_{kind}", object_id=object_id, pieces=convex, mass_kg=mass, com_obj=com,
                   inertia_obj=_spd(inertia, mass), T_world_obj=T0)
    pieces = [render_piece(f"obj{object_id}_part{i}", object_id, p[0], p[1], smooth=False) for i, p in enumerate(parts)]
    return SceneObject(object_id=object_id, category="distractor", name=kind,
                       dims={k: float(v) for k, v in dims.items()},
                       fill_fraction=0.0, liquid=None, T_world_obj=T0, mass_kg=mass, com_obj=com, transparent=False,
                       pieces_obj=pieces, sim_body=body, upright=True)


def _spd(inertia: np.ndarray, mass: float) -> np.ndarray:
    """Symmetrise an inertia tensor (trimesh's about the origin is fine for settling) and floor its eigenvalues."""
    inertia = 0.5 * (inertia + inertia.T)
    w, V = np.linalg.eigh(inertia)
    w = np.maximum(w, 1e-7 * mass)
    return (V * w) @ V.T
