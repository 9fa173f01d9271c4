"""Bench scenes: the composer that samples vessels, distractors, their placement, background, lights and camera.

A :class:`BenchScene` is plain data — objects with poses and render pieces, lighting and
camera — sampled by :func:`sample_scene` from a generator and a config, placed physically
by MuJoCo settling (:mod:`transgrasp.sim`). The renderer and the sensor read it; the
dataset writer records it in ``meta.json``. The parts: objects (:mod:`~transgrasp.synth.objects`),
vessels and their liquid (:mod:`~transgrasp.synth.vessels`), distractors
(:mod:`~transgrasp.synth.distractors`), placing and settling (:mod:`~transgrasp.synth.placing`),
table, wall and lights (:mod:`~transgrasp.synth.background`), materials (:mod:`~transgrasp.synth.materials`).

Convention
----------
World frame: table top z = 0, +z up, metres. ``T_world_obj`` maps an object's frame
(labware: origin at the outer bottom centre, +z along the axis) to the world.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.background import sample_lighting, world_pieces
from transgrasp.synth.camera import sample_eye_in_hand_pose
from transgrasp.synth.config import SceneConfig
from transgrasp.synth.distractors import distractor_object
from transgrasp.synth.materials import AIR_IOR, NOMINAL_GLASS_IOR, WATER_IOR, coated
from transgrasp.synth.objects import SceneObject
from transgrasp.synth.placing import place_objects
from transgrasp.synth.render import Lighting, RenderPiece
from transgrasp.synth.room import MAX_ROOM_PARTS, lab_world_pieces
from transgrasp.synth.vessels import level_liquids, vessel_object

__all__ = [
    "BenchScene",
    "bsdf_capacity",
    "piece_capacity",
    "sample_scene",
    "scene_pieces",
]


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
        objects.append(vessel_object(rng, cfg, i + 1, upright))
    for j in range(n_distractors):
        objects.append(distractor_object(rng, n_vessels + j + 1))
    spread = cfg.single_spread_m if scenario == "single" else cfg.clutter_spread_m
    objects = level_liquids(place_objects(rng, objects, spread, cfg.settle_seconds, timings))
    vessels = [o for o in objects if o.transparent] or objects
    target = np.mean([o.T_world_obj.translation for o in vessels], axis=0) if vessels else np.zeros(3)
    target = np.array([target[0], target[1], cfg.look_at_height_m])
    T_world_cam = sample_eye_in_hand_pose(rng, target, cfg.camera_distance_m, cfg.camera_elevation_deg)
    if cfg.lab.enabled:
        background, windows, bg_record = lab_world_pieces(rng, cfg, T_world_cam, target, intrinsics, spread)
        lighting, light_record = sample_lighting(rng, cfg, target, windows)
    else:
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


def bsdf_capacity(cfg: SceneConfig) -> list[dict[str, Any]]:
    """One BSDF spec per instance the largest scene of ``cfg`` can need (for ``render.reserve_bsdfs``).

    Values are placeholders; what matters is each spec's kind and which of its parameters are
    textures, colours or numbers.
    """
    tex = {"texture": np.full((cfg.texture_size, cfg.texture_size, 3), 0.5, dtype=np.float32)}
    grey = np.array([0.5, 0.45, 0.4])  # unequal channels: an RGB colour, as real draws are (equal ones load as grey)
    n_vessels = max(1, int(cfg.clutter_vessels[1]))
    n_parts = 2 * max(0, int(cfg.clutter_distractors[1]))  # a distractor has at most two parts
    n_parts += _VESSEL_EXTRAS * n_vessels + _lab_plain_pieces(cfg)
    return ([coated(tex, 0.2)] * 2 + [{"type": "diffuse", "reflectance": tex}]
            + [coated(grey, 0.2)] * n_parts
            + [{"type": "plastic", "int_ior": WATER_IOR, "ext_ior": NOMINAL_GLASS_IOR, "diffuse_reflectance": grey},
               {"type": "plastic", "int_ior": WATER_IOR, "ext_ior": AIR_IOR, "diffuse_reflectance": grey}] * n_vessels)


#: Opaque extras a vessel may carry: foot ring, cap, graduation marks (:func:`transgrasp.synth.vessels.vessel_extras`).
_VESSEL_EXTRAS = 3


def _lab_plain_pieces(cfg: SceneConfig) -> int:
    """Untextured background pieces of the lab room at most: floor, wall, parts of the room objects."""
    return 2 + MAX_ROOM_PARTS * max(0, int(cfg.lab.room_objects[1])) if cfg.lab.enabled else 0


def piece_capacity(cfg: SceneConfig) -> int:
    """Most render pieces a scene of ``cfg`` can have: table, wall, 3 + extras per vessel, 2 per distractor, room."""
    return (2 + (3 + _VESSEL_EXTRAS) * max(1, int(cfg.clutter_vessels[1])) + 2 * max(0, int(cfg.clutter_distractors[1]))
            + _lab_plain_pieces(cfg))
