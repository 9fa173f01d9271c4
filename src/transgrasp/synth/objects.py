"""An object on the bench as the dataset records it, and render pieces made from its meshes.

Convention
----------
World frame: table top z = 0, +z up, metres. ``T_world_obj`` maps an object's frame
(labware: origin at the outer bottom centre, +z along the axis) to the world. Render pieces of an
object hold their vertices in the object frame until :func:`transgrasp.synth.scene.scene_pieces`
poses them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.synth.render import RenderPiece

__all__ = ["SceneObject", "concat_meshes", "render_piece"]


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


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [float(x) for x in v.ravel()]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _smooth(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Split vertices at creases sharper than 30° and give them averaged normals (smooth glass)."""
    return trimesh.graph.smooth_shade(mesh, angle=np.radians(30.0))


def render_piece(name: str, object_id: int, mesh: trimesh.Trimesh, bsdf: dict[str, Any], *, flip: bool = False,
                 smooth: bool = True, **kwargs: Any) -> RenderPiece:
    """A :class:`RenderPiece` of ``mesh`` (faces reversed with ``flip``; smooth-shaded normals unless ``smooth=False``).

    ``kwargs`` go to :class:`RenderPiece` (``see_through``, ``medium``, ``uv``).
    """
    if flip:
        mesh = mesh.copy()
        mesh.faces = mesh.faces[:, ::-1]
    m = _smooth(mesh) if smooth else mesh
    normals = np.asarray(m.vertex_normals, dtype=np.float64) if smooth else None
    return RenderPiece(name=name, object_id=object_id, vertices_world=np.asarray(m.vertices, dtype=np.float64),
                       faces=np.asarray(m.faces, dtype=np.int64), bsdf=bsdf, vertex_normals=normals, **kwargs)


def concat_meshes(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh of several (trimesh's concatenation, checked to give one ``Trimesh``)."""
    out = trimesh.util.concatenate(meshes)
    if not isinstance(out, trimesh.Trimesh):
        raise InputError("internal: concatenating meshes did not give one mesh")
    return out
