"""A parametric glass vessel: meshes, radius profiles, liquid, mass properties, collision pieces.

Convention
----------
Object frame ("obj"): origin at the centre of the outer bottom, +z up along the axis,
metres. Meshes, radii, heights, centres of mass, inertias and collision pieces are all
in it. ``fill`` is the fraction of :attr:`Vessel.capacity_m3`, the volume up to the
maker's nominal mark (:attr:`Vessel.fill_line_m`, below the rim): ``fill = 1`` holds
the nominal volume, as a chemist means "a 50 ml flask filled to 50 %" (25 ml).
The liquid is upright with a flat free surface (the vessel at rest).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from scipy.optimize import brentq

from transgrasp.core.errors import InputError
from transgrasp.labware.collision import CollisionPiece, wall_pieces
from transgrasp.labware.profiles import (
    build_outer_profile,
    cavity_volume_below,
    check_dims,
    foot_of,
    offset_profile,
    radius_at,
    spout_push,
    spout_push_max,
)

__all__ = ["BOROSILICATE_DENSITY_KG_M3", "MassProperties", "Vessel", "combine_mass_properties"]

BOROSILICATE_DENSITY_KG_M3 = 2230.0  # borosilicate 3.3 (Duran, Pyrex), ISO 3585
MESH_SECTIONS = 64  # angular sections of the revolved meshes
_LIQUID_CACHE = 32


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass properties in the object frame.

    Attributes:
        mass_kg: total mass.
        com_m: (3,) centre of mass in "obj", metres.
        inertia_kg_m2: (3, 3) inertia tensor about the centre of mass, axes of "obj".
        glass_mass_kg: the glass alone.
        liquid_mass_kg: the liquid alone.
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    glass_mass_kg: float
    liquid_mass_kg: float


def combine_mass_properties(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Combine ``(mass_kg, com_m (3,), inertia about own CoM (3,3))`` bodies (parallel-axis theorem)."""
    mass = float(sum(m for m, _, _ in parts))
    if mass <= 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * np.asarray(c) for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, I in parts:
        d = np.asarray(c) - com
        inertia += np.asarray(I) + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return mass, np.asarray(com, dtype=np.float64), inertia


def _revolve(polygon: np.ndarray, sections: int) -> trimesh.Trimesh:
    """Revolve an ``(r, z)`` polygon whose two ends lie on the axis into a closed mesh.

    Radii are scaled by ``sqrt(phi / sin(phi))`` (phi = 2 pi / sections) so each N-gon slice has
    the area of its true circle: volumes, masses and centre-of-mass heights of the faceted mesh
    equal those of the exact solid of revolution.
    """
    phi = 2.0 * np.pi / sections
    area_scale = np.sqrt(phi / np.sin(phi))
    pts = polygon.copy()
    pts[:, 0] *= area_scale
    mesh = trimesh.creation.revolve(pts, sections=sections)
    return mesh


def _mass_of(mesh: trimesh.Trimesh, density: float) -> tuple[float, np.ndarray, np.ndarray]:
    if len(mesh.faces) == 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    props = trimesh.triangles.mass_properties(mesh.triangles, density=density)
    return float(props["mass"]), np.asarray(props["center_mass"]), np.asarray(props["inertia"])


class Vessel:
    """One glass vessel built by revolving its wall profile.

    Args:
        kind: one of :data:`transgrasp.labware.KINDS`.
        dims: the kind's dimensions in metres (:data:`transgrasp.labware.profiles.KIND_DIMS`),
            optionally ``fill_line_m`` (height of the nominal mark; computed from the nominal
            volume when absent).
        nominal_volume_m3: the labelled capacity (m³).
        name: a label (catalogue name).

    Raises:
        InputError: unknown kind, missing/negative/inconsistent dimensions, or a nominal volume
            that does not fit below the rim.
    """

    def __init__(self, kind: str, dims: Mapping[str, float], nominal_volume_m3: float, name: str = "") -> None:
        self.kind = kind
        self.name = name or kind
        self.dims = check_dims(kind, dims)
        try:
            nominal = float(nominal_volume_m3)
        except (TypeError, ValueError):
            raise InputError(f"nominal_volume_m3 must be a number (m³), got {nominal_volume_m3!r}") from None
        if not np.isfinite(nominal) or nominal <= 0.0:
            raise InputError(f"nominal_volume_m3 must be a positive volume in m³, got {nominal_volume_m3!r}")
        if nominal > 0.05:
            raise InputError(f"nominal_volume_m3 = {nominal} is over 50 litres; volumes are m³ (1 ml = 1e-6 m³)")
        self.nominal_volume_m3 = nominal
        chain, thickness = build_outer_profile(kind, self.dims)
        self._chain = chain
        self._inner = offset_profile(chain, thickness)
        self._foot = foot_of(kind, self.dims)
        if self._foot is not None:
            rf, hf = self._foot
            self._outer = np.vstack([[0.0, 0.0], [rf, 0.0], [rf, hf], chain[1:]])
        else:
            self._outer = chain
        self.wall_thickness_m = float(np.median(thickness[1:]) if len(thickness) > 1 else thickness[0])
        self.height_m = float(self._outer[-1, 1])
        self.rim_height_m = self.height_m
        self.inner_bottom_m = float(self._inner[0, 1])
        self.max_outer_radius_m = float(self._outer[:, 0].max())
        self.brim_volume_m3 = float(cavity_volume_below(self._inner, self.height_m))
        if "fill_line_m" in self.dims:
            self.fill_line_m = self.dims["fill_line_m"]
            if not self.inner_bottom_m < self.fill_line_m <= self.height_m:
                raise InputError(
                    f"fill_line_m = {self.fill_line_m:.4f} m must lie between the inner bottom "
                    f"({self.inner_bottom_m:.4f} m) and the rim ({self.height_m:.4f} m)"
                )
        else:
            if nominal > self.brim_volume_m3:
                raise InputError(
                    f"{self.name}: nominal volume {nominal * 1e6:.1f} ml exceeds the brim-full volume "
                    f"{self.brim_volume_m3 * 1e6:.1f} ml of these dimensions; enlarge the vessel or lower the volume"
                )
            self.fill_line_m = self._height_for_volume(nominal)
            self.dims["fill_line_m"] = self.fill_line_m
        self.capacity_m3 = float(cavity_volume_below(self._inner, self.fill_line_m))
        self._glass_mesh: trimesh.Trimesh | None = None
        self._cavity_mesh: trimesh.Trimesh | None = None
        self._glass_mass: tuple[float, np.ndarray, np.ndarray] | None = None
        self._liquid: OrderedDict[float, trimesh.Trimesh] = OrderedDict()
        self._pieces: dict[tuple[str, str], tuple[CollisionPiece, ...]] = {}

    # ------------------------------------------------------------------ profiles
    @property
    def outer_profile(self) -> np.ndarray:
        """(N, 2) ``(r, z)`` outer surface from the bottom centre to the outer rim (a copy)."""
        return self._outer.copy()

    @property
    def inner_profile(self) -> np.ndarray:
        """(M, 2) ``(r, z)`` inner (cavity) surface from the inner bottom centre to the inner rim (a copy)."""
        return self._inner.copy()

    @property
    def glass_section(self) -> np.ndarray:
        """(K, 2) closed meridional polygon of the glass, counter-clockwise in ``(r, z)``."""
        return np.vstack([self._outer, self._inner[::-1]])

    def outer_radius_at(self, z_m: np.ndarray | float) -> np.ndarray:
        """Outer radius (m) at heights ``z_m`` (any shape, metres in "obj"); 0 above the rim or below 0."""
        return radius_at(self._outer, z_m)

    def inner_radius_at(self, z_m: np.ndarray | float) -> np.ndarray:
        """Cavity radius (m) at heights ``z_m``; 0 below the inner bottom and above the rim."""
        return radius_at(self._inner, z_m)

    # ------------------------------------------------------------------ liquid
    def _check_fill(self, fill: float) -> float:
        try:
            f = float(fill)
        except (TypeError, ValueError):
            raise InputError(f"fill must be a number in [0, 1] (fraction of capacity), got {fill!r}") from None
        if not np.isfinite(f) or f < 0.0 or f > 1.0:
            raise InputError(
                f"fill must be a fraction of capacity in [0, 1], got {fill!r}"
                + ("; pass a fraction, not a percentage" if np.isfinite(f) and 1.0 < f <= 100.0 else "")
            )
        return f

    @staticmethod
    def _check_density(density: float) -> float:
        try:
            rho = float(density)
        except (TypeError, ValueError):
            raise InputError(f"liquid_density_kg_m3 must be a number, got {density!r}") from None
        if not np.isfinite(rho) or rho <= 0.0 or rho > 25000.0:
            raise InputError(f"liquid_density_kg_m3 must be in (0, 25000] kg/m³ (water = 1000), got {density!r}")
        return rho

    def _height_for_volume(self, volume_m3: float) -> float:
        if volume_m3 <= 0.0:
            return self.inner_bottom_m
        top = self.height_m
        return float(
            brentq(
                lambda h: float(cavity_volume_below(self._inner, h)) - volume_m3, self.inner_bottom_m, top, xtol=1e-12
            )
        )

    def liquid_volume_m3(self, fill: float) -> float:
        """Liquid volume (m³) at ``fill`` (fraction of capacity)."""
        return self._check_fill(fill) * self.capacity_m3

    def liquid_height_m(self, fill: float) -> float:
        """Height of the free surface above the outer bottom (m), vessel upright."""
        return self._height_for_volume(self.liquid_volume_m3(fill))

    def liquid_mass_kg(self, fill: float, liquid_density_kg_m3: float = 1000.0) -> float:
        return self.liquid_volume_m3(fill) * self._check_density(liquid_density_kg_m3)

    def spill_margin_m(self, fill: float) -> float:
        """Rim height minus free-surface height (m), upright and at rest."""
        return self.rim_height_m - self.liquid_height_m(fill)

    # ------------------------------------------------------------------ meshes
    def _with_spout(self, mesh: trimesh.Trimesh) -> trimesh.Trimesh:
        """Push vertices radially out by the beaker's lip displacement (identity without a spout)."""
        if "spout_m" not in self.dims or len(mesh.vertices) == 0:
            return mesh
        v = mesh.vertices.copy()
        r = np.hypot(v[:, 0], v[:, 1])
        push = spout_push(self.dims, np.arctan2(v[:, 1], v[:, 0]), v[:, 2])
        moved = (r > 0) & (push > 0)
        v[moved, :2] *= ((r[moved] + push[moved]) / r[moved])[:, None]
        return trimesh.Trimesh(v, mesh.faces, process=False)

    def glass_mesh(self) -> trimesh.Trimesh:
        """Watertight glass solid in "obj" (cached; copy before modifying). A spout points along +x."""
        if self._glass_mesh is None:
            self._glass_mesh = self._with_spout(_revolve(self.glass_section, MESH_SECTIONS))
        return self._glass_mesh

    def cavity_mesh(self) -> trimesh.Trimesh:
        """Watertight inner cavity up to the rim plane in "obj" (cached)."""
        if self._cavity_mesh is None:
            poly = np.vstack([self._inner, [[0.0, self.height_m]]])
            self._cavity_mesh = self._with_spout(_revolve(poly, MESH_SECTIONS))
        return self._cavity_mesh

    def liquid_mesh(self, fill: float) -> trimesh.Trimesh:
        """Watertight liquid body at ``fill`` with a flat surface (empty mesh at fill 0; cached)."""
        f = self._check_fill(fill)
        key = round(f, 12)
        if key in self._liquid:
            self._liquid.move_to_end(key)
            return self._liquid[key]
        h = self.liquid_height_m(f)
        if f == 0.0:
            mesh = trimesh.Trimesh()
        else:
            keep = self._inner[:, 1] < h
            r_h = float(radius_at(self._inner, h))
            poly = np.vstack([self._inner[keep], [[r_h, h], [0.0, h]]])
            mesh = self._with_spout(_revolve(poly, MESH_SECTIONS))
        self._liquid[key] = mesh
        if len(self._liquid) > _LIQUID_CACHE:
            self._liquid.popitem(last=False)
        return mesh

    # ------------------------------------------------------------------ physics
    @property
    def glass_volume_m3(self) -> float:
        return float(self.glass_mesh().volume)

    @property
    def glass_mass_kg(self) -> float:
        return self._glass_props()[0]

    def _glass_props(self) -> tuple[float, np.ndarray, np.ndarray]:
        if self._glass_mass is None:
            self._glass_mass = _mass_of(self.glass_mesh(), BOROSILICATE_DENSITY_KG_M3)
        return self._glass_mass

    def mass_properties(self, fill: float = 0.0, liquid_density_kg_m3: float = 1000.0) -> MassProperties:
        """Glass plus liquid (rigid, upright free surface) as one rigid body in "obj".

        Args:
            fill: fraction of capacity in [0, 1].
            liquid_density_kg_m3: liquid density (water 1000).

        Returns:
            :class:`MassProperties` with the inertia about the combined centre of mass.
        """
        f = self._check_fill(fill)
        rho = self._check_density(liquid_density_kg_m3)
        glass = self._glass_props()
        liquid = _mass_of(self.liquid_mesh(f), rho)
        mass, com, inertia = combine_mass_properties([glass, liquid])
        return MassProperties(mass, com, inertia, glass[0], liquid[0])

    def collision_pieces(self, sectors: int = 20, tol_m: float = 3e-4) -> list[CollisionPiece]:
        """Convex pieces of the glass for MuJoCo (see :mod:`transgrasp.labware.collision`; cached per arguments)."""
        key = (repr(sectors), repr(tol_m))
        if key not in self._pieces:
            self._pieces[key] = tuple(self._build_pieces(sectors, tol_m))
        return list(self._pieces[key])

    def _build_pieces(self, sectors: int, tol_m: float) -> list[CollisionPiece]:
        if "spout_m" not in self.dims:
            return wall_pieces(self._chain, self._inner, self._foot, sectors=sectors, tol_m=tol_m)
        dims = self.dims
        return wall_pieces(
            self._chain,
            self._inner,
            self._foot,
            sectors=sectors,
            tol_m=tol_m,
            push_max=lambda a, b, z: spout_push_max(dims, a, b, z),
            push_from_z=self.height_m - 3.0 * dims["spout_m"],
        )

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description that rebuilds this exact vessel with :meth:`from_dict`."""
        return {
            "name": self.name,
            "kind": self.kind,
            "nominal_volume_m3": self.nominal_volume_m3,
            "dims": dict(self.dims),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Vessel:
        if not isinstance(data, Mapping):
            raise InputError(f"vessel description must be a mapping, got {type(data).__name__}")
        missing = [k for k in ("kind", "nominal_volume_m3", "dims") if k not in data]
        if missing:
            raise InputError(f"vessel description lacks {missing}; expected keys name, kind, nominal_volume_m3, dims")
        if not isinstance(data["dims"], Mapping):
            raise InputError("vessel description: 'dims' must be a mapping of dimension name to metres")
        return cls(data["kind"], data["dims"], data["nominal_volume_m3"], name=str(data.get("name", "")))

    def __repr__(self) -> str:
        return (
            f"Vessel({self.name!r}, kind={self.kind!r}, height={self.height_m * 1e3:.1f} mm, "
            f"capacity={self.capacity_m3 * 1e6:.1f} ml)"
        )
