"""Generated MJCF for the MuJoCo twin: table, free labware bodies and a parallel gripper.

The XML is written to be read: every body, joint, geom, tendon, actuator and equality is
named; visual and collision geometry use separate default classes (``visual``: group 1,
no contacts; ``collision``: group 3, with ``glass``, ``pad`` and ``table`` sub-classes),
as in mujoco_menagerie.

Physics settings (measured in ARCHITECTURE.md): elliptic friction cone, ``impratio`` 10,
2 ms step. A pyramidal cone or impratio 1 lets a held glass creep visibly; ``noslip``
iterations are left off because they hide real off-axis slip.

Gripper (frame ``tool``, execution's TCP convention: z = grasp approach, y = closing axis,
x = y × z, origin = grasp centre between the fingers, fingertips at ``tip_depth_m`` along z): two fingers on slide
joints,
coupled 1:1 by an equality constraint and driven through one tendon (``closure`` = sum of
the finger displacements = 90 mm − opening width) by a position actuator whose force is
clamped to the grip force limit — the force each pad pushes with once the fingers stall
on the object. Rubber pads (μ = 0.8 on glass, torsional friction from a ~5 mm patch).

Driven base: the gripper base body is welded (soft equality) to a mocap body that follows
the plan's Cartesian tool poses. Why not six actuated joints: a mocap weld tracks a
Cartesian plan exactly up to the weld's stiffness with no gain tuning, no joint-chain
singularities and no IK, and the contact reaction on the arm stays bounded by the weld's
impedance (an industrial arm is likewise much stiffer than the grasp). Reachability is
checked by the planner (execution's workspace: reach annulus, fingertips above the table). The
executor leads the mocap target by the weld's velocity lag (2τ·v), so the TCP follows the plan to
< 0.1 mm at 0.5 m/s. The gripper links have gravity compensation, as a real arm's controller provides.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import matrix_to_quat
from transgrasp.sim.bodies import SimBody

__all__ = [
    "GRIPPER_BODY",
    "MOCAP_BODY",
    "GripperConfig",
    "PhysicsConfig",
    "TableConfig",
    "WorldConfig",
    "build_world_xml",
    "compile_world",
    "warnings_of",
]

GRIPPER_BODY = "gripper_base"
MOCAP_BODY = "tool_target"
LEFT_FINGER_JOINT = "finger_left_slide"
RIGHT_FINGER_JOINT = "finger_right_slide"
GRIP_ACTUATOR = "grip"
PAD_GEOMS = ("pad_left", "pad_right")


@dataclass
class PhysicsConfig:
    timestep_s: float = 0.002
    """Integration step (s); 2 ms resolves pad contacts on thin glass walls."""
    cone: str = "elliptic"
    """Friction cone; elliptic is needed for slip to be physical (pyramidal creeps)."""
    impratio: float = 10.0
    """Frictional-to-normal constraint impedance ratio; ≈10 makes friction stiff (no creep)."""
    solver_iterations: int = 50
    """Main solver iterations per step."""
    integrator: str = "implicitfast"
    """Integrator; implicitfast is stable with the damped finger joints."""
    gravity_ms2: float = 9.81
    """Magnitude of gravity along -z (m/s^2)."""


@dataclass
class GripperConfig:
    stroke_m: float = 0.09
    """Maximum opening between the pad faces (m); 90 mm."""
    pad_friction: float = 0.8
    """Sliding friction of the rubber pads on glass (MuJoCo uses the max of the pair)."""
    pad_torsional_m: float = 0.004
    """Torsional friction (m): μ times the effective radius of the pad's contact patch (~5 mm)."""
    pad_rolling_m: float = 0.0001
    """Rolling friction (m); small, rubber barely resists rolling of a cylinder."""
    pad_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    """MuJoCo solimp of pad contacts (the pads have contact priority). Near-rigid impedance: with the default
    (0.9, 0.95, 0.001) a wedge-loaded pinch (a cone's wall) creeps ~1 mm/s, 10x the creep of a real rubber pad;
    slip past the friction limit is unaffected (the drop threshold still matches m(g+a)/(2μ))."""
    pad_length_m: float = 0.04
    """Pad length along the approach axis (m)."""
    tip_depth_m: float = 0.02
    """Fingertip position along the approach from the TCP (m): the grasp's ``depth`` (graspnetAPI)."""
    pad_height_m: float = 0.022
    """Pad extent along the height axis (m)."""
    pad_thickness_m: float = 0.004
    """Pad thickness along the closing axis (m)."""
    finger_mass_kg: float = 0.05
    """Mass of each finger (kg)."""
    base_mass_kg: float = 0.6
    """Mass of the gripper base (kg)."""
    grip_force_n: float = 20.0
    """Default force limit each pad pushes with (N); trials may override it per grasp."""
    grip_kp_n_per_m: float = 4000.0
    """Position gain of the grip actuator on the closure (N/m) before the force clamp."""
    finger_damping_ns_per_m: float = 4.0
    """Viscous damping of each finger slide (N s/m); low, so even a 0.5 N force limit closes in time."""
    weld_timeconst_s: float = 0.01
    """Time constant of the mocap weld (s): the base's tracking stiffness."""


@dataclass
class TableConfig:
    half_size_m: tuple[float, float] = (0.6, 0.6)
    """Drawn half extents of the table top in x, y (m). It collides as the infinite plane z = 0: a plane
    collides with the many convex glass pieces at half the cost of a box, and nothing can fall off."""
    friction: float = 0.5
    """Sliding friction of the table surface."""


@dataclass
class WorldConfig:
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """Solver and integration settings."""
    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The parallel gripper."""
    table: TableConfig = field(default_factory=TableConfig)
    """The bench."""
    with_gripper: bool = True
    """Include the gripper (False for settling scenes)."""
    with_visual: bool = True
    """Include visual meshes of bodies that carry one."""


def _fmt(values: np.ndarray | list[float] | tuple[float, ...], digits: int = 6) -> str:
    return " ".join(f"{float(v):.{digits}g}" for v in np.asarray(values, dtype=np.float64).reshape(-1))


def _sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrs.items()})


def _defaults(root: ET.Element, cfg: WorldConfig, *, glass_friction: float) -> None:
    g = cfg.gripper
    default = _sub(root, "default")
    _sub(default, "geom", solref="0.004 1", solimp="0.95 0.99 0.001 0.5 2")
    visual = _sub(default, "default", class_="visual")
    _sub(visual, "geom", contype="0", conaffinity="0", group="1", density="0")
    collision = _sub(default, "default", class_="collision")
    _sub(collision, "geom", group="3", density="0", condim="3")
    glass = _sub(collision, "default", class_="glass")
    _sub(glass, "geom", friction=_fmt([glass_friction, 0.002, 0.0001]), condim="3", rgba="0.7 0.85 0.95 0.35")
    pad = _sub(collision, "default", class_="pad")
    _sub(
        pad,
        "geom",
        friction=_fmt([g.pad_friction, g.pad_torsional_m, g.pad_rolling_m]),
        condim="4",
        solimp=_fmt(g.pad_solimp),
        rgba="0.15 0.15 0.15 1",
        priority="1",
    )
    finger = _sub(collision, "default", class_="finger")
    _sub(finger, "geom", friction="0.3 0.002 0.0001", rgba="0.6 0.6 0.65 1")
    table = _sub(collision, "default", class_="table")
    _sub(table, "geom", friction=_fmt([cfg.table.friction, 0.002, 0.0001]), rgba="0.55 0.45 0.35 1")


def _add_body(world: ET.Element, asset: ET.Element, body: SimBody, with_visual: bool) -> None:
    name = body.mjcf_name
    T = body.T_world_obj
    el = _sub(world, "body", name=name, pos=_fmt(T.translation), quat=_fmt(matrix_to_quat(T.rotation)))
    _sub(el, "freejoint", name=f"{name}_free")
    i = body.inertia_obj
    _sub(
        el,
        "inertial",
        pos=_fmt(body.com_obj),
        mass=f"{body.mass_kg:.6g}",
        fullinertia=_fmt([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]),
    )
    glass_friction = _fmt([body.friction, 0.002, 0.0001])
    for k, piece in enumerate(body.pieces):
        mesh_name = f"{name}_{piece.name}_{k}"
        _sub(asset, "mesh", name=mesh_name, vertex=_fmt(piece.vertices_obj), inertia="convex")
        _sub(el, "geom", name=f"{name}_col_{k}", class_="glass", type="mesh", mesh=mesh_name, friction=glass_friction)
    if with_visual and body.visual_vertices_obj is not None and body.visual_faces is not None:
        vis = f"{name}_visual"
        _sub(
            asset,
            "mesh",
            name=vis,
            vertex=_fmt(body.visual_vertices_obj),
            face=" ".join(str(int(f)) for f in np.asarray(body.visual_faces).reshape(-1)),
            inertia="shell",
        )
        _sub(el, "geom", name=f"{name}_vis", class_="visual", type="mesh", mesh=vis, rgba="0.8 0.9 1 0.3")


def _add_gripper(world: ET.Element, cfg: GripperConfig) -> None:
    # Tool frame (execution's convention): z = approach, y = closing axis, x = y × z; origin = grasp centre.
    # Pads: length along z ending at the fingertip (z = tip_depth_m), faces at y = ±opening/2.
    p_half = np.array([cfg.pad_height_m, cfg.pad_thickness_m, cfg.pad_length_m]) / 2
    half_stroke = cfg.stroke_m / 2
    finger_t = 0.006  # finger plate thickness behind the pad (m)
    palm_gap = 0.012  # clearance between the pads' rear ends and the palm (m)
    pad_z = cfg.tip_depth_m - p_half[2]
    palm_half_z = 0.015
    palm_z = pad_z - p_half[2] - palm_gap - palm_half_z
    _sub(world, "body", name=MOCAP_BODY, mocap="true", pos="0 0 0.5")
    base = _sub(world, "body", name=GRIPPER_BODY, pos="0 0 0.5", gravcomp="1")
    _sub(base, "freejoint", name="gripper_free")
    _sub(base, "inertial", pos=_fmt([0, 0, palm_z]), mass=f"{cfg.base_mass_kg:.6g}", diaginertia="0.002 0.002 0.002")
    _sub(
        base,
        "geom",
        name="palm",
        class_="finger",
        type="box",
        pos=_fmt([0, 0, palm_z]),
        size=_fmt([0.02, half_stroke + finger_t + 0.01, palm_half_z]),
    )
    _sub(base, "site", name="tcp", pos="0 0 0", size="0.003", rgba="1 0 0 1")
    for side, sign, joint in (("left", 1.0, LEFT_FINGER_JOINT), ("right", -1.0, RIGHT_FINGER_JOINT)):
        y_pad = sign * (half_stroke + p_half[1])
        f = _sub(base, "body", name=f"finger_{side}", pos=_fmt([0, y_pad, pad_z]), gravcomp="1")
        _sub(
            f,
            "joint",
            name=joint,
            type="slide",
            axis=_fmt([0, -sign, 0]),
            range=_fmt([0, half_stroke]),
            damping=f"{cfg.finger_damping_ns_per_m:.6g}",
            armature="0.01",
        )
        _sub(f, "inertial", pos="0 0 0", mass=f"{cfg.finger_mass_kg:.6g}", diaginertia="2e-5 2e-5 2e-5")
        _sub(f, "geom", name=f"pad_{side}", class_="pad", type="box", size=_fmt(p_half))
        plate_half_z = p_half[2] + palm_gap / 2
        _sub(
            f,
            "geom",
            name=f"finger_{side}_plate",
            class_="finger",
            type="box",
            pos=_fmt([0, sign * (p_half[1] + finger_t / 2), -palm_gap / 2]),
            size=_fmt([p_half[0], finger_t / 2, plate_half_z]),
        )


def build_world_xml(
    bodies: list[SimBody], config: WorldConfig | None = None, *, model_name: str = "transgrasp_twin"
) -> str:
    """Generate the MJCF of a bench with ``bodies`` (and the gripper unless disabled).

    Args:
        bodies: free bodies at their ``T_world_obj`` poses; names must be unique.
        config: physics, gripper and table settings.
    Returns:
        Pretty-printed MJCF XML.
    """
    cfg = config or WorldConfig()
    names = [b.mjcf_name for b in bodies]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputError(f"bodies must have unique (object_id, name) pairs; duplicated: {dup}")
    ph = cfg.physics
    if ph.cone not in ("elliptic", "pyramidal"):
        raise InputError(f"physics.cone must be 'elliptic' or 'pyramidal', got {ph.cone!r}")
    root = ET.Element("mujoco", model=model_name)
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(
        root,
        "option",
        timestep=f"{ph.timestep_s:.6g}",
        cone=ph.cone,
        impratio=f"{ph.impratio:.6g}",
        iterations=str(ph.solver_iterations),
        integrator=ph.integrator,
        gravity=_fmt([0, 0, -ph.gravity_ms2]),
    )
    n_pieces = sum(len(b.pieces) for b in bodies)
    _sub(root, "size", memory=f"{max(16, 4 + n_pieces // 4)}M")
    visual = _sub(root, "visual")
    _sub(visual, "global", offwidth="1280", offheight="960")
    _sub(visual, "headlight", ambient="0.45 0.45 0.45", diffuse="0.5 0.5 0.5")
    glass_friction = bodies[0].friction if bodies else 0.4
    _defaults(root, cfg, glass_friction=glass_friction)
    asset = _sub(root, "asset")
    _sub(
        asset,
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        rgb1="0.75 0.8 0.9",
        rgb2="0.3 0.35 0.4",
        width="64",
        height="64",
    )
    _sub(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        rgb1="0.55 0.45 0.35",
        rgb2="0.5 0.4 0.3",
        width="256",
        height="256",
    )
    _sub(asset, "material", name="table_wood", texture="grid", texrepeat="8 8")
    world = _sub(root, "worldbody")
    _sub(world, "light", name="key", pos="0.3 -0.5 1.5", dir="-0.2 0.3 -1", directional="true")
    hx, hy = cfg.table.half_size_m
    _sub(
        world,
        "geom",
        name="table",
        class_="table",
        type="plane",
        size=_fmt([hx, hy, 0.01]),
        pos="0 0 0",
        material="table_wood",
    )
    _sub(world, "camera", name="overview", pos="0.7 -0.7 0.6", xyaxes="0.707 0.707 0 -0.3 0.3 0.9")
    for body in bodies:
        _add_body(world, asset, body, cfg.with_visual)
    if cfg.with_gripper:
        g = cfg.gripper
        if not 0.02 <= g.stroke_m <= 0.3:
            raise InputError(f"gripper.stroke_m must be in [0.02, 0.3] m, got {g.stroke_m}")
        _add_gripper(world, g)
        tendon = _sub(root, "tendon")
        fixed = _sub(tendon, "fixed", name="closure")
        _sub(fixed, "joint", joint=LEFT_FINGER_JOINT, coef="1")
        _sub(fixed, "joint", joint=RIGHT_FINGER_JOINT, coef="1")
        eq = _sub(root, "equality")
        _sub(
            eq,
            "weld",
            name="base_to_target",
            body1=GRIPPER_BODY,
            body2=MOCAP_BODY,
            solref=_fmt([g.weld_timeconst_s, 1]),
            solimp="0.95 0.99 0.001 0.5 2",
        )
        _sub(
            eq,
            "joint",
            name="fingers_coupled",
            joint1=LEFT_FINGER_JOINT,
            joint2=RIGHT_FINGER_JOINT,
            polycoef="0 1 0 0 0",
            solref="0.004 1",
        )
        act = _sub(root, "actuator")
        _sub(
            act,
            "position",
            name=GRIP_ACTUATOR,
            tendon="closure",
            kp=f"{g.grip_kp_n_per_m:.6g}",
            ctrlrange=_fmt([0, g.stroke_m]),
            forcerange=_fmt([-g.grip_force_n, g.grip_force_n]),
        )
        contact = _sub(root, "contact")
        _sub(contact, "exclude", name="fingers_no_self", body1="finger_left", body2="finger_right")
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def compile_world(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Compile MJCF to a model and fresh data, turning MuJoCo compile errors into :class:`InputError`."""
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"the generated MJCF does not compile: {exc}") from exc
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def warnings_of(data: mujoco.MjData) -> dict[str, int]:
    """Non-zero MuJoCo warning counters (``mjWARN_*`` name -> count) of ``data``."""
    out = {}
    for name, w in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        n = int(data.warning[int(w)].number)
        if n:
            out[name] = n
    return out
