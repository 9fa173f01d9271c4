"""Synthetic scenes (:mod:`transgrasp.synth`) as twin bodies.

Two entry points: :func:`bodies_from_scene` for a live ``BenchScene`` (exact bodies, used by the
trial runner) and :func:`bodies_from_meta` for a written sample's ``meta.json`` (vessels rebuilt
exactly from their labware record; opaque distractors rebuilt from their recorded kind and
dimensions as convex boxes/cylinders with their recorded mass).

Convention
----------
World frame = synth's world: table top z = 0, +z up; ``T_world_obj`` from the scene.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.sim.bodies import ConvexPiece, SimBody, box_vertices
from transgrasp.sim.labware_adapter import vessel_to_body

__all__ = ["bodies_from_meta", "bodies_from_scene", "twin_scene"]


def _vessel_from_record(record: dict[str, Any]) -> Any:
    from transgrasp.labware import Vessel

    return Vessel.from_dict(record)


def bodies_from_scene(scene: Any) -> list[SimBody]:
    """Bodies of a synth ``BenchScene``: vessels with liquid geometry for the slosh model, distractors as settled."""
    bodies = []
    for obj in scene.objects:
        if obj.transparent and "vessel" in obj.extra:
            bodies.append(
                vessel_to_body(
                    _vessel_from_record(obj.extra["vessel"]),
                    object_id=obj.object_id,
                    fill_fraction=float(obj.fill_fraction),
                    T_world_obj=obj.T_world_obj,
                    name=obj.name,
                )
            )
        else:
            bodies.append(obj.sim_body.with_pose(obj.T_world_obj))
    return bodies


def _solid_inertia(mesh: trimesh.Trimesh, mass: float) -> tuple[np.ndarray, np.ndarray]:
    mesh = mesh.copy()
    mesh.density = mass / max(mesh.volume, 1e-12)
    return np.asarray(mesh.center_mass, dtype=np.float64), np.asarray(mesh.moment_inertia, dtype=np.float64)


def _distractor_body(o: dict[str, Any], T: RigidTransform) -> SimBody:
    kind = str(o.get("catalogue_name", ""))
    dims = o.get("dims", {})
    mass = float(o.get("mass_kg", 0.05))
    if kind == "box":
        ext = np.array([dims["x_m"], dims["y_m"], dims["z_m"]], dtype=np.float64)
        mesh = trimesh.creation.box(ext)
        mesh.apply_translation([0, 0, ext[2] / 2])
        pieces = (ConvexPiece(box_vertices(ext / 2, centre=[0, 0, ext[2] / 2]), "box"),)
    elif kind == "bottle":
        r, h = float(dims["radius_m"]), float(dims["height_m"])
        mesh = trimesh.creation.cylinder(radius=r, height=h, sections=24)
        mesh.apply_translation([0, 0, h / 2])
        pieces = (ConvexPiece(np.asarray(mesh.vertices), "body"),)
    elif kind == "tool":
        hr, length = float(dims["handle_radius_m"]), float(dims["length_m"])
        mesh = trimesh.creation.cylinder(radius=hr, height=length, sections=16)
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        mesh.apply_translation([0, 0, hr])
        pieces = (ConvexPiece(np.asarray(mesh.vertices), "handle"),)
    else:
        raise InputError(f"meta object {o.get('id')}: unknown distractor kind {kind!r} (expected box, bottle, tool)")
    com, inertia = _solid_inertia(mesh, mass)
    return SimBody(
        name=f"distractor_{kind}",
        object_id=int(o["id"]),
        pieces=pieces,
        mass_kg=mass,
        com_obj=com,
        inertia_obj=inertia,
        T_world_obj=T,
        friction=0.5,
    )


def bodies_from_meta(meta: dict[str, Any]) -> list[SimBody]:
    """Bodies of a synthetic sample from its ``meta.json`` (``objects`` list with ``T_world_obj``)."""
    objects = meta.get("objects")
    if not isinstance(objects, list) or not objects:
        raise InputError("meta has no 'objects' list; is this a transgrasp synthetic sample's meta.json?")
    bodies = []
    for o in objects:
        try:
            T = RigidTransform.from_matrix(np.asarray(o["T_world_obj"], dtype=np.float64), "obj", "world")
            oid = int(o["id"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"meta object {o.get('id', '?')} lacks a valid id/T_world_obj: {exc}") from exc
        if o.get("transparent") and "vessel" in o:
            bodies.append(
                vessel_to_body(
                    _vessel_from_record(o["vessel"]),
                    object_id=oid,
                    fill_fraction=float(o.get("fill_fraction", 0.0)),
                    T_world_obj=T,
                    name=str(o.get("catalogue_name", "vessel")),
                )
            )
        else:
            bodies.append(_distractor_body(o, T))
    return bodies


def world_xml_from_meta(meta_path: str | Path, *, with_gripper: bool = True) -> str:
    """MJCF of a written synthetic sample (``DIR/<id>/meta.json``): table, every object, and the gripper."""
    import json

    from transgrasp.sim.mjcf import WorldConfig, build_world_xml

    path = Path(meta_path)
    if path.is_dir():
        path = path / "meta.json"
    if not path.exists():
        raise InputError(f"{path} does not exist; pass a synthetic sample folder or its meta.json")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path} is not valid JSON: {exc}") from exc
    return build_world_xml(bodies_from_meta(meta), WorldConfig(with_gripper=with_gripper))


def twin_scene(
    scene: Any,
    instance_ids: np.ndarray,
    *,
    min_pixels: int = 200,
    settle_s: float = 1.0,
    max_move_m: float = 0.002,
    max_turn_deg: float = 2.0,
    max_tilt_deg: float = 10.0,
) -> tuple[list[SimBody], list[int]]:
    """Twin bodies of a synth scene, re-settled in the twin, and the ids a trial may target.

    A target is a glass vessel with ≥ ``min_pixels`` visible pixels that stands upright (axis within
    ``max_tilt_deg`` of vertical) and stays put (≤ ``max_move_m``, ≤ ``max_turn_deg``) while the twin
    settles the scene again — a body that moves was not at rest in the twin and would not match the images.
    """
    from transgrasp.sim.settle import settle

    bodies = bodies_from_scene(scene)
    res = settle(bodies, seconds=settle_s, lift_to_table=False)
    targets = []
    for obj, body, T in zip(scene.objects, bodies, res.poses, strict=True):
        moved = float(np.linalg.norm(T.translation - body.T_world_obj.translation))
        turn = float(
            np.degrees(np.arccos(np.clip((np.trace(T.rotation.T @ body.T_world_obj.rotation) - 1) / 2, -1, 1)))
        )
        tilt = float(np.degrees(np.arccos(np.clip(T.rotation[2, 2], -1, 1))))
        visible = int(np.count_nonzero(instance_ids == obj.object_id))
        if (
            obj.transparent
            and visible >= min_pixels
            and moved <= max_move_m
            and turn <= max_turn_deg
            and tilt <= max_tilt_deg
        ):
            targets.append(int(obj.object_id))
    return [b.with_pose(T) for b, T in zip(bodies, res.poses, strict=True)], targets
