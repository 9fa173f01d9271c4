"""MuJoCo digital twin: world building, settling, plan execution and trial success criteria."""

from transgrasp.sim.bodies import ConvexPiece, SimBody, box_vertices, cup_body
from transgrasp.sim.mjcf import (
    GripperConfig,
    PhysicsConfig,
    TableConfig,
    WorldConfig,
    build_world_xml,
    compile_world,
    warnings_of,
)
from transgrasp.sim.settle import SettleError, SettleResult, settle, settle_bodies

__all__ = [
    "ConvexPiece",
    "GripperConfig",
    "PhysicsConfig",
    "SettleError",
    "SettleResult",
    "SimBody",
    "TableConfig",
    "WorldConfig",
    "box_vertices",
    "build_world_xml",
    "compile_world",
    "cup_body",
    "settle",
    "settle_bodies",
    "warnings_of",
]
