"""Parametric laboratory glassware: revolved meshes, liquid, mass properties, MuJoCo collision pieces.

Object frame ("obj"): origin at the centre of the outer bottom, +z up along the axis, metres.
"""

from transgrasp.labware.catalogue import VesselSpec, catalogue, make_vessel, vary_dims
from transgrasp.labware.collision import CollisionPiece
from transgrasp.labware.profiles import KIND_DIMS, KINDS
from transgrasp.labware.render import render_catalogue_png
from transgrasp.labware.vessel import BOROSILICATE_DENSITY_KG_M3, MassProperties, Vessel, combine_mass_properties

__all__ = [
    "BOROSILICATE_DENSITY_KG_M3",
    "KINDS",
    "KIND_DIMS",
    "CollisionPiece",
    "MassProperties",
    "Vessel",
    "VesselSpec",
    "catalogue",
    "combine_mass_properties",
    "make_vessel",
    "render_catalogue_png",
    "vary_dims",
]
