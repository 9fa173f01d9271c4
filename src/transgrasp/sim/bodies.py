"""Rigid bodies the MuJoCo twin simulates: convex collision pieces plus mass properties.

A :class:`SimBody` is everything the simulator needs to know about one object: its name
and instance id, the convex pieces its collision shape is made of (object frame), its
mass, centre of mass and inertia (object frame, about the CoM), its pose on the table
and, optionally, a visual mesh. Vessels from :mod:`transgrasp.labware` convert through
:func:`transgrasp.sim.labware_adapter.vessel_to_body`; :func:`cup_body` builds a simple parametric cup from box pieces
(a glass cylinder shell with a base) for tests and quick checks without labware, :func:`box_body` a closed
rectangular vessel (a square media bottle) as one box piece.

Convention
----------
Object frame ``obj``: origin at the centre of the vessel's base (bottom outside surface),
+z along the vessel axis (up when upright). World frame ``world``: table top is the plane
z = 0, +z up. ``T_world_obj`` maps object-frame points to world points. SI units.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform

__all__ = [
    "GLASS_DENSITY_KG_M3",
    "WATER_DENSITY_KG_M3",
    "ConvexPiece",
    "SimBody",
    "box_body",
    "box_vertices",
    "cup_body",
]

GLASS_DENSITY_KG_M3 = 2230.0
"""Borosilicate glass (Schott Duran)."""
WATER_DENSITY_KG_M3 = 1000.0

_NAME_RE = re.compile(r"[^A-Za-z0-9_]+")


def safe_name(name: str) -> str:
    """An MJCF-friendly identifier: letters, digits and underscores only."""
    out = _NAME_RE.sub("_", str(name)).strip("_")
    return out or "body"


@dataclass(frozen=True)
class ConvexPiece:
    """One convex collision piece: the convex hull of ``vertices_obj``.

    Attributes:
        vertices_obj: (V, 3) float64, metres, object frame; V >= 4, not coplanar.
        name: short label (e.g. ``"wall07"``, ``"base"``).
    """

    vertices_obj: np.ndarray
    name: str = "piece"

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices_obj, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4:
            raise InputError(f"collision piece {self.name!r}: vertices must be (V>=4, 3), got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise InputError(f"collision piece {self.name!r}: vertices contain NaN or inf")
        centred = v - v.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if sv[-1] < 1e-7:
            raise InputError(
                f"collision piece {self.name!r} is flat (its vertices are coplanar); give it a thickness > 0"
            )
        v = v.copy()
        v.setflags(write=False)
        object.__setattr__(self, "vertices_obj", v)


@dataclass(frozen=True)
class SimBody:
    """A free rigid body in the twin.

    Attributes:
        name: human name (``"beaker_100ml"``); sanitised for MJCF.
        object_id: instance id in the scene (matches ``Grasp.object_id`` and the instance masks).
        pieces: convex collision pieces in the object frame.
        mass_kg: total mass (glass + liquid).
        com_obj: (3,) centre of mass, object frame, metres.
        inertia_obj: (3, 3) inertia tensor about the CoM, object-frame axes, kg m^2.
        T_world_obj: pose on the table (``from_frame="obj"``, ``to_frame="world"``).
        visual_vertices_obj / visual_faces: optional triangle mesh drawn by the renderer only.
        friction: sliding friction of the glass surface against other non-pad surfaces.
        fill_fraction: liquid fill (0..1) for the slosh model; 0 for solids.
        liquid_radius_m: free-surface radius at the fill level (slosh model); 0 when empty.
        liquid_depth_m: liquid depth at the fill level (slosh model); 0 when empty.
        rim_height_m: height of the rim above the base (object frame z).
        freeboard_m: rim height minus the resting liquid surface height (slosh spill margin); 0 when empty.
        meta: free-form extra data (kind, catalogue size, ...), copied into trial logs.
    """

    name: str
    object_id: int
    pieces: tuple[ConvexPiece, ...]
    mass_kg: float
    com_obj: np.ndarray
    inertia_obj: np.ndarray
    T_world_obj: RigidTransform
    visual_vertices_obj: np.ndarray | None = None
    visual_faces: np.ndarray | None = None
    friction: float = 0.4
    fill_fraction: float = 0.0
    liquid_radius_m: float = 0.0
    liquid_depth_m: float = 0.0
    rim_height_m: float = 0.0
    freeboard_m: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.pieces:
            raise InputError(f"body {self.name!r} has no collision pieces; give it at least one convex piece")
        object.__setattr__(self, "pieces", tuple(self.pieces))
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise InputError(f"body {self.name!r}: mass_kg must be > 0, got {self.mass_kg}")
        com = np.asarray(self.com_obj, dtype=np.float64).reshape(-1)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise InputError(f"body {self.name!r}: com_obj must be 3 finite numbers (metres)")
        inertia = np.asarray(self.inertia_obj, dtype=np.float64)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise InputError(f"body {self.name!r}: inertia_obj must be a finite 3x3 matrix (kg m^2)")
        if not np.allclose(inertia, inertia.T, atol=1e-12 + 1e-6 * np.abs(inertia).max()):
            raise InputError(f"body {self.name!r}: inertia_obj is not symmetric")
        eig = np.linalg.eigvalsh(inertia)
        if eig[0] <= 0:
            raise InputError(f"body {self.name!r}: inertia_obj must be positive definite (eigenvalues {eig})")
        if eig[0] + eig[1] < eig[2] * (1 - 1e-6):
            raise InputError(
                f"body {self.name!r}: inertia_obj violates the triangle inequality (principal {eig}); "
                "it cannot belong to a real rigid body"
            )
        if self.T_world_obj.from_frame != "obj" or self.T_world_obj.to_frame != "world":
            raise InputError(
                f"body {self.name!r}: T_world_obj must map 'obj' to 'world', got T_{self.T_world_obj.to_frame}_"
                f"{self.T_world_obj.from_frame}"
            )
        if not 0.0 <= self.fill_fraction <= 1.0:
            raise InputError(f"body {self.name!r}: fill_fraction must be in [0, 1], got {self.fill_fraction}")
        if not self.friction > 0:
            raise InputError(f"body {self.name!r}: friction must be > 0")
        object.__setattr__(self, "com_obj", com)
        object.__setattr__(self, "inertia_obj", 0.5 * (inertia + inertia.T))

    @property
    def mjcf_name(self) -> str:
        """Body name in the generated MJCF: ``obj<id>_<name>``."""
        return f"obj{int(self.object_id)}_{safe_name(self.name)}"

    def with_pose(self, T_world_obj: RigidTransform) -> SimBody:
        """The same body at another pose."""
        return _replace(self, T_world_obj=T_world_obj)

    def vertices_world(self) -> np.ndarray:
        """All collision-piece vertices in the world frame, (sum V, 3)."""
        return self.T_world_obj.apply(np.concatenate([p.vertices_obj for p in self.pieces]))


def _replace(body: SimBody, **changes: Any) -> SimBody:
    import dataclasses

    return dataclasses.replace(body, **changes)


def box_vertices(
    half_extents: npt.ArrayLike, rotation: npt.ArrayLike | None = None, centre: npt.ArrayLike | None = None
) -> np.ndarray:
    """The 8 corners (8, 3) of a box with ``half_extents`` (3,), rotated then shifted to ``centre``."""
    h = np.asarray(half_extents, dtype=np.float64)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    corners = signs * h
    if rotation is not None:
        corners = corners @ np.asarray(rotation, dtype=np.float64).T
    if centre is not None:
        corners = corners + np.asarray(centre, dtype=np.float64)
    return corners


def _shell_mass_properties(
    radius_m: float, height_m: float, wall_m: float, base_m: float, density: float
) -> tuple[float, float, np.ndarray]:
    """Mass, CoM height and inertia (about CoM) of an open-top cylindrical shell with a flat base."""
    r_in = radius_m - wall_m
    h_wall = height_m - base_m
    m_wall = density * np.pi * (radius_m**2 - r_in**2) * h_wall
    m_base = density * np.pi * radius_m**2 * base_m
    z_wall = base_m + h_wall / 2
    z_base = base_m / 2
    m = m_wall + m_base
    z_c = (m_wall * z_wall + m_base * z_base) / m
    ixx_wall = m_wall * ((radius_m**2 + r_in**2) / 4 + h_wall**2 / 12) + m_wall * (z_wall - z_c) ** 2
    ixx_base = m_base * (radius_m**2 / 4 + base_m**2 / 12) + m_base * (z_base - z_c) ** 2
    izz = m_wall * (radius_m**2 + r_in**2) / 2 + m_base * radius_m**2 / 2
    return m, z_c, np.diag([ixx_wall + ixx_base, ixx_wall + ixx_base, izz])


def _liquid_mass_properties(r_in: float, base_m: float, liquid_h: float) -> tuple[float, float, np.ndarray]:
    m = WATER_DENSITY_KG_M3 * np.pi * r_in**2 * liquid_h
    z_c = base_m + liquid_h / 2
    ixx = m * (r_in**2 / 4 + liquid_h**2 / 12)
    return m, z_c, np.diag([ixx, ixx, m * r_in**2 / 2])


def cup_body(
    name: str = "cup",
    object_id: int = 1,
    *,
    radius_m: float = 0.0255,
    height_m: float = 0.07,
    wall_m: float = 0.0015,
    base_m: float = 0.003,
    fill_fraction: float = 0.5,
    n_wedges: int = 24,
    T_world_obj: RigidTransform | None = None,
    friction: float = 0.4,
) -> SimBody:
    """A glass cylinder shell with a flat base, as box pieces, with glass + water mass properties.

    The defaults are a 100 ml low-form beaker (outer Ø 51 mm, 70 mm tall, 1.5 mm wall): empty mass
    ≈ 57 g; filling is liquid of water density up to ``fill_fraction`` of the inner height.

    Args:
        radius_m, height_m, wall_m, base_m: outer radius, total height, wall and base thickness.
        fill_fraction: liquid fill of the inner height (0..1), treated as rigid mass here
            (the slosh model handles the free surface).
        n_wedges: number of wall boxes in the ring (each a tangential slab of the wall).
        T_world_obj: pose; defaults to upright at the world origin (base on the table).
    """
    if not (radius_m > wall_m > 0 and height_m > base_m > 0):
        raise InputError("cup_body needs radius_m > wall_m > 0 and height_m > base_m > 0")
    if n_wedges < 6:
        raise InputError(f"cup_body needs at least 6 wall pieces, got {n_wedges}")
    r_mid = radius_m - wall_m / 2
    # Each wall slab covers its angular sector's chord at the mid radius (slightly overlapping neighbours).
    half_len = r_mid * np.tan(np.pi / n_wedges) * 1.02
    h_wall = height_m - base_m
    pieces = []
    for k in range(n_wedges):
        phi = 2 * np.pi * k / n_wedges
        c, s = np.cos(phi), np.sin(phi)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        centre = np.array([r_mid * c, r_mid * s, base_m + h_wall / 2])
        pieces.append(ConvexPiece(box_vertices([wall_m / 2, half_len, h_wall / 2], R, centre), f"wall{k:02d}"))
    # Base: a prism over the n-gon of the outer radius.
    ang = 2 * np.pi * np.arange(n_wedges) / n_wedges
    ring = np.stack([radius_m * np.cos(ang), radius_m * np.sin(ang)], axis=1)
    base = np.concatenate([np.c_[ring, np.zeros(n_wedges)], np.c_[ring, np.full(n_wedges, base_m)]])
    pieces.append(ConvexPiece(base, "base"))
    m_g, z_g, i_g = _shell_mass_properties(radius_m, height_m, wall_m, base_m, GLASS_DENSITY_KG_M3)
    r_in = radius_m - wall_m
    liquid_h = float(np.clip(fill_fraction, 0, 1)) * h_wall
    mass, z_c, inertia = m_g, z_g, i_g
    if liquid_h > 1e-6:
        m_l, z_l, i_l = _liquid_mass_properties(r_in, base_m, liquid_h)
        mass = m_g + m_l
        z_c = (m_g * z_g + m_l * z_l) / mass
        shift = np.diag([1.0, 1.0, 0.0])
        inertia = i_g + m_g * (z_g - z_c) ** 2 * shift + i_l + m_l * (z_l - z_c) ** 2 * shift
    T = T_world_obj if T_world_obj is not None else RigidTransform(from_frame="obj", to_frame="world")
    return SimBody(
        name=name,
        object_id=object_id,
        pieces=tuple(pieces),
        mass_kg=float(mass),
        com_obj=np.array([0.0, 0.0, z_c]),
        inertia_obj=inertia,
        T_world_obj=T,
        friction=friction,
        fill_fraction=float(fill_fraction),
        liquid_radius_m=float(r_in) if liquid_h > 1e-6 else 0.0,
        liquid_depth_m=float(liquid_h),
        rim_height_m=float(height_m),
        freeboard_m=float(height_m - base_m - liquid_h) if liquid_h > 1e-6 else 0.0,
        meta={"kind": "cup", "radius_m": radius_m, "height_m": height_m, "wall_m": wall_m},
    )


def box_body(
    name: str = "square_bottle",
    object_id: int = 1,
    *,
    size_m: tuple[float, float, float] = (0.06, 0.06, 0.12),
    mass_kg: float = 0.15,
    T_world_obj: RigidTransform | None = None,
    friction: float = 0.4,
) -> SimBody:
    """A closed rectangular vessel (a square media bottle, a box) as one box piece standing on its base.

    The collision shape is the box ``|x| <= w/2, |y| <= l/2, 0 <= z <= h`` (object frame: origin at the centre
    of the base); the mass is spread as in a thin-walled glass box (all of it in the six faces), with the
    friction of the vessels' glass.

    Args:
        size_m: width (x), length (y), height (z), metres.
        mass_kg: total mass (a 250 ml square glass bottle, empty: about 0.15 kg).
        T_world_obj: pose; defaults to upright at the world origin (base on the table).
    """
    w, length, h = (float(v) for v in size_m)
    if not (w > 0 and length > 0 and h > 0) or not mass_kg > 0:
        raise InputError(f"box_body needs positive sides and mass, got size_m={size_m}, mass_kg={mass_kg}")
    piece = ConvexPiece(box_vertices([w / 2, length / 2, h / 2], centre=[0.0, 0.0, h / 2]), "box")
    # thin shell: each face a plate of mass proportional to its area, about the box's centre
    a = np.array([w, length, h])
    faces = [(k, s) for k in range(3) for s in (-1.0, 1.0)]
    areas = np.array([np.prod(np.delete(a, k)) for k, _ in faces])
    m_face = mass_kg * areas / areas.sum()
    inertia = np.zeros((3, 3))
    for (k, s), m in zip(faces, m_face):
        i, j = [q for q in range(3) if q != k]
        # plate of sides a_i, a_j at offset s a_k / 2 along k
        d = np.zeros(3)
        d[k] = s * a[k] / 2
        plate = np.zeros(3)
        plate[i] = m * a[j] ** 2 / 12  # about axis i: the plate's extent along j
        plate[j] = m * a[i] ** 2 / 12
        plate[k] = m * (a[i] ** 2 + a[j] ** 2) / 12
        inertia += np.diag(plate) + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    T = T_world_obj if T_world_obj is not None else RigidTransform(from_frame="obj", to_frame="world")
    return SimBody(
        name=name,
        object_id=object_id,
        pieces=(piece,),
        mass_kg=float(mass_kg),
        com_obj=np.array([0.0, 0.0, h / 2]),
        inertia_obj=inertia,
        T_world_obj=T,
        friction=friction,
        rim_height_m=h,
        meta={"kind": "box", "size_m": [w, length, h]},
    )
