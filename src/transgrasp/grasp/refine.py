"""Geometry–physics aware refinement (paper Sec. III-C): score, gate, rank, choose or refuse.

``S_final = w0 S_raw + w1 S_radial + w2 S_angle + w3 S_centroid + w4 S_anti + w5 S_Q``

Every component is kept per candidate in :class:`ScoredGrasps` (named columns) so a
user sees why a grasp ranked where it did. Safety gates reject candidates whose
approach is tilted from the ideal beyond a limit, whose centre is off the centre of
mass beyond a limit, whose Q1 is 0, that are wider than the stroke, that collide, or
whose pads do not both touch the object. When none pass, :meth:`ScoredGrasps.choose`
returns a :class:`Refusal` with the reasons counted — never a silent best-of-bad.

For an upright object (side grasps) the candidates handed in are joined by the side sweep
(``RefineConfig.side_sweep``, :func:`transgrasp.grasp.sampler.side_sweep_grasps`): side grasps across the
object's axis at every height the centre-of-mass gate can pass, every approach direction and shallow tilts.
They go through the same scores and gates (component ``swept`` = 1; :attr:`ScoredGrasps.given` marks the
others, e.g. for a generator-only baseline). The sweep is lazy: its poses join stage A with their raw score
bounded by 1; their contact depths and pad contacts — which decide whether the sweep keeps a pose (both pads
on the object, ``min_points_between`` points between them) and give its raw score — are computed in stage B,
for the poses the ranking reaches. Poses found not kept leave the list, as :func:`side_sweep_grasps` would
drop them; those never reached stay with raw NaN (``not_computed``). Exhaustive scoring (``top_k=None``)
therefore lists exactly the candidates of the eager sweep, and the bound keeps the top-k exact. Scene points
that no other point stands near are stray sensor returns and do not count as obstacles (``isolated_radius_m``).

Speed (branch and bound, exact): stage A — the pose-only terms (S_raw, S_radial, S_angle,
S_centroid) and gates (tilt, offset, width) — runs on all N candidates. Stage B — pad contacts,
collisions, S_anti and a cheap Q1 upper bound (``quality.q1_upper_bound``) — and stage C — the
exact Q1 (one qhull per candidate) — run lazily, best upper bound first, until ``top_k`` exact
passing scores beat every remaining upper bound (S_anti and S_Q lie in [0, 1], so
``partial + w4 + w5`` bounds a candidate before stage B and ``partial + w4 S_anti + w5 S_Q^up``
after it). Candidates whose contact line leaves a friction cone have Q1 = 0 exactly (no hull).
``top_k=None`` computes every component for every candidate. The top ``top_k`` (indices, order,
scores) are identical either way (tested); components never computed are NaN.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from transgrasp.core.config import from_dict
from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane
from transgrasp.grasp.contacts import JawContacts, jaw_contacts, revolution_contact_cloud
from transgrasp.grasp.gripper import CollisionScene, GripperConfig, collision_scene, gripper_path_collides
from transgrasp.grasp.quality import (
    angle_score,
    antipodal_score,
    approach_angle,
    centroid_offsets,
    centroid_score,
    ferrari_canny_q1,
    line_in_friction_cones,
    q1_reference,
    q1_upper_bound,
    radial_distance,
    soft_finger_wrenches,
)
from transgrasp.grasp.sampler import (
    MAX_COORDINATE_M,
    SideSweepConfig,
    check_object_cloud,
    check_object_geometry,
    contact_depths,
    drop_isolated_points,
    side_sweep_poses,
    side_sweep_raw,
    voxel_downsample,
)

__all__ = [
    "COMPONENTS",
    "GATES",
    "GateConfig",
    "GraspRefiner",
    "RefineConfig",
    "Refusal",
    "ScoreWeights",
    "ScoredGrasps",
    "normalise_scores",
    "revolution_contact_cloud",
    "score_grasps",
]

COMPONENTS = ("raw", "radial", "angle", "centroid", "anti", "q")
"""Score components in the order of the paper's weights w0..w5."""
GATES = ("no_contact", "width", "collision", "tilt", "centroid_offset", "q1_zero", "inferred_contacts")
"""Safety gates, in the order they are reported."""


@dataclass
class ScoreWeights:
    """Weights ``w0..w5`` of ``S_final`` (fit them with ``transgrasp calibrate``)."""

    raw: float = 0.10
    """w0: the candidate generator's own (task-agnostic) score."""
    radial: float = 0.20
    """w1: closeness of the grasp centre to the principal axis."""
    angle: float = 0.25
    """w2: approach direction versus the ideal (side grasp for upright vessels)."""
    centroid: float = 0.20
    """w3: closeness of the grasp centre to the centre of mass."""
    anti: float = 0.10
    """w4: antipodal condition (0/1)."""
    q: float = 0.15
    """w5: normalised Ferrari–Canny Q1."""

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, c) for c in COMPONENTS], dtype=np.float64)

    @classmethod
    def from_json(cls, path: str | Path) -> ScoreWeights:
        """Weights from a ``transgrasp calibrate`` output (``{"weights": {...}}``) or a flat mapping."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"weights file not found: {path}")
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from exc
        if isinstance(data, dict) and isinstance(data.get("weights"), dict):
            data = data["weights"]
        if not isinstance(data, dict):
            raise InputError(f"{path}: expected a mapping of weights {list(COMPONENTS)}")
        return from_dict(cls, data)


@dataclass
class GateConfig:
    """Safety gates (a candidate failing any is rejected)."""

    max_tilt_deg: float = 30.0
    """Largest |θ_app − θ_ideal|."""
    max_centroid_offset_m: float = 0.030
    """Largest distance of the grasp centre from the centre of mass."""
    reject_q1_zero: bool = True
    """Reject grasps that are not force closure (Q1 = 0)."""
    reject_collisions: bool = True
    """Reject grasps whose fingers or palm hit the scene or the table."""
    inferred_contacts: Literal["never", "low_quality", "always"] = "low_quality"
    """Refuse grasps whose two contacts both lie on inferred surface (the unseen back of an object model): never,
    only when the model's fit quality is below 'good' ('low_quality'), or always. Needs ``contact_observed``."""
    approach_path_m: tuple[float, ...] = (0.03, 0.06, 0.10)
    """The collision gate also tests the gripper retreated along its approach by these distances: the
    path from the planner's pre-grasp pose (0.10 m back) must be free too, or the approach pushes a
    neighbour away (seen in the twin's clutter trials before this check)."""


@dataclass
class RefineConfig:
    """Scoring and gating settings."""

    weights: ScoreWeights = field(default_factory=ScoreWeights)
    """Component weights."""
    sigma_radial_m: float = 0.010
    """σ_r of S_radial."""
    sigma_angle_deg: float = 12.0
    """σ_a of S_angle."""
    sigma_centroid_m: float = 0.015
    """σ_c of S_centroid."""
    ideal: Literal["auto", "side", "top"] = "auto"
    """Ideal approach: 'side' (orthogonal to the axis), 'top' (down along the table normal), or 'auto':
    side when the axis is within ``upright_tol_deg`` of up (upright vessel), top otherwise."""
    side_theta_ideal_deg: float = 90.0
    """θ_ideal for side grasps: angle between approach and the vessel axis."""
    top_theta_ideal_deg: float = 180.0
    """θ_ideal for top-down grasps: angle between approach and the table's up direction."""
    upright_tol_deg: float = 30.0
    """Axis tilt from up below which a vessel counts as upright (auto mode)."""
    friction_mu: float = 0.5
    """Friction coefficient for S_anti and Q1: conservative for rubber on (possibly wet) glass;
    the simulator uses 0.8."""
    cone_edges: int = 8
    """Friction-cone edges per contact in Q1."""
    torque_length_m: float | None = None
    """ρ, torques are divided by it; None = the object's radius (at least 5 mm)."""
    top_k: int | None = 10
    """Exact Q1 only as far as needed for an exact top-k; None = exhaustive."""
    q1_batch: int = 8
    """Candidates per exact-Q1 batch in the branch-and-bound loop."""
    voxel_m: float = 0.003
    """The object cloud is thinned to this voxel size before contact tests (0 = keep all)."""
    collision_voxel_m: float = 0.003
    """Voxel size of the scene cloud for collision tests (well below the 10 mm finger thickness)."""
    revolution_model: Literal["auto", "off"] = "auto"
    """'auto': when the object frame came from a surface-of-revolution fit (``axis_method == "normals"``), contacts
    use the model's radial normals and the visible points rotated 180° about the axis stand in for the unseen back
    (camera normals are unreliable exactly where side grasps touch: at the silhouette). 'off': the raw cloud only."""
    table_clearance_m: float = 0.002
    """Box corners closer than this to the table collide."""
    min_collision_points: int = 2
    """Scene points inside a finger or palm box that count as a collision."""
    isolated_radius_m: float = 0.006
    """Scene points with fewer than ``isolated_min_neighbours`` others within this radius are stray sensor returns,
    not obstacles (:func:`transgrasp.grasp.sampler.drop_isolated_points`)."""
    isolated_min_neighbours: int = 2
    """See ``isolated_radius_m``; 0 keeps every scene point."""
    gates: GateConfig = field(default_factory=GateConfig)
    """Safety gates."""
    side_sweep: SideSweepConfig = field(default_factory=SideSweepConfig)
    """For side grasps (an upright object), the candidates are joined by a grid of side grasps across the
    object's axis (:func:`transgrasp.grasp.sampler.side_sweep_grasps`): every height, every approach direction
    around it, shallow tilts. Around a crowded vessel the collision-free windows are narrow and the generator's
    candidates (random seeds, 30° approach steps) rarely hit them; without the sweep the few free candidates left
    are tilted or off-centre and the gates refuse them. ``side_sweep.enabled = False``: score only the given ones."""
    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The gripper (stroke, fingers, pads)."""


@dataclass(frozen=True)
class Refusal:
    """No candidate passed the safety gates.

    Attributes:
        reasons: gate name -> number of candidates it rejected (a candidate may fail several).
        n_candidates: how many were scored.
        message: one line for people.
    """

    reasons: dict[str, int]
    n_candidates: int
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"status": "refused", "reasons": dict(self.reasons), "n_candidates": self.n_candidates,
                "message": self.message}


@dataclass(frozen=True)
class ScoredGrasps:
    """All candidates with every score component, gate result and the ranking.

    Attributes:
        grasps: the given candidates in input order, then those of the refiner's side sweep (``swept``
            component 1; see ``RefineConfig.side_sweep``); their score column is still ``S_raw``. A swept pose the
            ranking never reached had neither its contact depth nor its pad contacts (hence its raw score)
            computed: its score and depth columns hold 0 and its ``raw`` component is NaN.
        components: name -> (N,) array: the six weighted terms (``COMPONENTS``), ``final``
            (S_final), ``swept`` (1 for the side sweep's candidates, 0 for the given ones), and diagnostics
            ``q1`` (unnormalised), ``tilt_deg``, ``axial_offset_m``,
            ``lateral_offset_m``, ``radial_dist_m``, ``theta_n_deg``, ``n_between``, ``upper_bound``.
            ``q``/``q1``/``final`` are NaN where Q1 was not computed; ``raw`` (and the contact terms) of a
            swept pose where its contacts were not.
        failures: gate name -> (N,) bool.
        q1_reason: (N,) str from ``quality.Q1_REASONS`` or ``"not_computed"``.
        order: indices of passing candidates, best first (all with exact Q1).
        contacts, contact_normals: (N, 2, 3) pad contacts and outward normals (NaN if none).
        ideal_mode: "side" or "top" as resolved.
    """

    grasps: GraspGroup
    components: dict[str, np.ndarray]
    failures: dict[str, np.ndarray]
    q1_reason: np.ndarray
    order: np.ndarray
    contacts: np.ndarray
    contact_normals: np.ndarray
    ideal_mode: str
    weights: ScoreWeights

    def __len__(self) -> int:
        return len(self.grasps)

    @property
    def given(self) -> np.ndarray:
        """(N,) bool: the candidate was handed in (not added by the side sweep)."""
        return np.asarray(self.components["swept"] == 0, dtype=bool)

    @property
    def passed(self) -> np.ndarray:
        """(N,) bool: passed every gate (and Q1 was computed)."""
        mask = np.zeros(len(self), dtype=bool)
        mask[self.order] = True
        return mask

    def ranked(self, k: int | None = None) -> GraspGroup:
        """Passing grasps, best first, with ``S_final`` in the score column."""
        idx = self.order if k is None else self.order[:k]
        out = self.grasps[idx].copy()  # type: ignore[union-attr]
        out.scores = self.components["final"][idx]
        return out

    def choose(self) -> Grasp | Refusal:
        """The best passing grasp (score = S_final), or a :class:`Refusal` with counted reasons."""
        if len(self.order) == 0:
            return self.refusal()
        best = self.ranked(1)
        return best[0]  # type: ignore[return-value]

    def refusal(self) -> Refusal:
        counts = {g: int(self.failures[g].sum()) for g in GATES if self.failures[g].any()}
        if len(self) == 0:
            counts = {"no_candidates": 1}
            msg = "no grasp candidates to score"
        else:
            parts = ", ".join(f"{k}: {v}" for k, v in counts.items())
            msg = f"all {len(self)} candidates failed the safety gates ({parts})"
        return Refusal(counts, len(self), msg)

    def record(self, i: int) -> dict[str, Any]:
        """One candidate as JSON-ready data: pose, width, components, failed gates."""
        g = self.grasps[int(i)]
        assert isinstance(g, Grasp)
        T = np.eye(4)
        T[:3, :3] = g.rotation
        T[:3, 3] = g.translation
        comps = {k: (None if not np.isfinite(v[i]) else float(v[i])) for k, v in self.components.items()}
        return {
            "index": int(i),
            "object_id": g.object_id,
            "T_cam_grasp": T.tolist(),
            "width_m": g.width,
            "depth_m": g.depth,
            "components": comps,
            "failed_gates": [k for k in GATES if self.failures[k][i]],
            "q1_reason": str(self.q1_reason[i]),
        }

    def records(self, k: int | None = None) -> list[dict[str, Any]]:
        """Ranked passing candidates as records (best first)."""
        idx = self.order if k is None else self.order[:k]
        return [self.record(int(i)) for i in idx]


def normalise_scores(scores: np.ndarray) -> np.ndarray:
    """Map generator scores to [0, 1]: negative -> 0; divided by the maximum when it exceeds 1
    (GraspNet-1Billion confidences can exceed 1). Order is preserved."""
    s = np.asarray(scores, dtype=np.float64)
    if s.size == 0:
        return s.copy()
    if not np.all(np.isfinite(s)):
        raise InputError("grasp scores contain NaN/inf")
    s = np.clip(s, 0.0, None)
    top = s.max()
    return s / top if top > 1.0 else s


def _ideal(cfg: RefineConfig, geometry: ObjectGeometry, up: np.ndarray) -> tuple[str, np.ndarray, float]:
    mode = cfg.ideal
    if mode == "auto":
        tilt = np.degrees(np.arccos(np.clip(abs(geometry.axis @ up), -1, 1)))
        mode = "side" if tilt <= cfg.upright_tol_deg else "top"
    if mode == "side":
        return "side", np.asarray(geometry.axis, dtype=np.float64), np.radians(cfg.side_theta_ideal_deg)
    return "top", up, np.radians(cfg.top_theta_ideal_deg)


def score_grasps(
    grasps: GraspGroup,
    cloud: PointCloud,
    geometry: ObjectGeometry,
    cfg: RefineConfig | None = None,
    *,
    scene_points: np.ndarray | None = None,
    table: TablePlane | None = None,
    com: np.ndarray | None = None,
    contact_observed: Callable[[np.ndarray], np.ndarray] | None = None,
    model_quality: str | None = None,
) -> ScoredGrasps:
    """Score, gate and rank candidates on one object.

    Args:
        grasps: N candidates (graspnetAPI layout) in the cloud's frame; their score column is
            ``S_raw`` (normalised to [0, 1] with :func:`normalise_scores`).
        cloud: the object's points with outward unit normals (frame e.g. "cam").
        geometry: the object's frame from :func:`transgrasp.geometry.fit_object_frame`, same frame.
        cfg: settings (defaults if None).
        scene_points: (P, 3) whole scene for collisions (the object cloud when None).
        table: support plane (same frame) for collisions and the "up" direction; without it
            "up" is the object axis (the vessel is taken as upright).
        com: (3,) centre of mass (e.g. liquid-aware, :func:`transgrasp.grasp.com.vessel_com`);
            the geometric centroid when None.
        contact_observed: ``points (M, 3) -> (M,) bool``: whether a contact lies on surface the sensor
            saw (e.g. :meth:`transgrasp.shape.RevolutionModel.observed`); each candidate's count is in the
            ``observed_contacts`` component and feeds the ``inferred_contacts`` gate. None: not judged.
        model_quality: the object model's fit quality (``good``/``fair``/``poor``) for that gate.

    Raises:
        InputError: empty or NaN cloud, missing normals, bad com.
        FrameMismatchError: grasps, cloud, geometry or table in different frames.
    """
    cfg = cfg or RefineConfig()
    check_object_cloud(cloud)
    check_object_geometry(geometry)
    for name, frame in (("grasps", grasps.frame), ("geometry", geometry.frame)) + (
        (("table", table.frame),) if table is not None else ()
    ):
        if frame != cloud.frame:
            raise FrameMismatchError(f"{name} are in frame {frame!r} but the object cloud is in {cloud.frame!r}")
    g = cfg.gripper
    centroid = np.asarray(geometry.centroid, dtype=np.float64)
    c_mass = centroid if com is None else np.asarray(com, dtype=np.float64).reshape(-1)
    if c_mass.shape != (3,) or not np.all(np.isfinite(c_mass)):
        raise InputError(f"com must be a finite 3-vector in frame {cloud.frame!r}, got {com!r}")
    axis = np.asarray(geometry.axis, dtype=np.float64)
    up = axis if table is None else table.normal
    mode, reference, theta_ideal = _ideal(cfg, geometry, up)

    assert cloud.normals is not None
    pts, nrm = voxel_downsample(cloud.points, cloud.normals, cfg.voxel_m)
    assert nrm is not None
    n_visible = len(pts)
    if cfg.revolution_model == "auto" and geometry.axis_method == "normals":
        pts, nrm = revolution_contact_cloud(pts, centroid, axis)
    raw_given = normalise_scores(grasps.scores)
    n_given = len(grasps)
    if mode == "side" and cfg.side_sweep.enabled:
        ids = grasps.object_ids
        # only heights the centre-of-mass gate can pass: the rest would be proposed to be refused
        com_h = float((c_mass - centroid) @ axis) * (1.0 if axis @ up >= 0 else -1.0)
        lim = cfg.gates.max_centroid_offset_m
        # the sweep's poses only: which of them both pads hold and their raw score come from the pad contacts,
        # computed in stage B for the poses the ranking reaches (side_sweep_grasps computes them for all)
        R_s, c_s, w_s, _ = side_sweep_poses(pts, geometry, cfg.side_sweep, cfg.gripper, table=table,
                                              height_window_m=(com_h - lim, com_h + lim), with_depths=False)
        if len(R_s):
            swept = GraspGroup.from_poses(
                R_s, c_s, widths_m=w_s, scores=None, heights_m=g.finger_width_m, depths_m=0.0,
                object_ids=int(ids[0]) if len(ids) and np.all(ids == ids[0]) else -1, frame=grasps.frame,
                check=False)
            raw_given = np.concatenate([raw_given, np.full(len(swept), np.nan)])
            grasps = GraspGroup(np.concatenate([grasps.array, swept.array]), frame=grasps.frame)
    scene = pts if scene_points is None else np.asarray(scene_points, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(scene)):
        raise InputError("scene_points contain NaN/inf; drop invalid pixels first")
    if np.abs(scene).max(initial=0.0) > MAX_COORDINATE_M:
        raise InputError(
            f"scene_points reach beyond {MAX_COORDINATE_M:g} m; they are metres (millimetres? divide by 1000)"
        )
    if scene_points is not None and len(pts) > n_visible:
        scene = np.concatenate([scene, pts[n_visible:]])  # the modelled back of the object is an obstacle too
    if table is not None:  # the plane test covers the table; its points would only cost time
        scene = scene[table.height_of(scene) > cfg.table_clearance_m]
    scene, _ = voxel_downsample(scene, None, cfg.collision_voxel_m)

    n = len(grasps)
    R = grasps.rotations
    t = grasps.translations.copy()
    w = grasps.widths.copy()
    d = grasps.depths.copy()
    d[n_given:] = np.nan  # the swept poses' depths: computed in stage B for those the ranking reaches
    if n and len(scene) and cfg.isolated_min_neighbours > 0 and cfg.isolated_radius_m > 0:
        # stray returns are judged only where a gripper box can reach: a sphere holding every candidate's boxes
        # on its whole approach path (the sum of the box extents bounds their distance from the grasp centre)
        mid = t.mean(axis=0)
        # a swept pose's depth (not computed yet) is at most the top of the sweep's depth range
        d_most = float(np.where(np.isnan(d), cfg.side_sweep.depth_range_m[1], d).max())
        box_reach = (max(d_most, 0.0) + g.finger_length_m + g.palm_depth_m
                     + max((*cfg.gates.approach_path_m, 0.0)) + float(w.max()) / 2 + g.finger_thickness_m
                     + g.palm_width_m / 2 + g.palm_height_m / 2 + 0.5 * np.sqrt(3) * cfg.collision_voxel_m)
        reach = float(np.linalg.norm(t - mid, axis=1).max()) + box_reach
        dist = np.linalg.norm(scene - mid, axis=1)
        # every point another one's 27-cell block counts lies within 2 sqrt(3) radius of it: with that margin the
        # verdict on each point inside the reach is the one the whole scene gives, whatever the crop's centre
        scene = drop_isolated_points(scene[dist < reach + 2 * np.sqrt(3) * cfg.isolated_radius_m + 1e-6],
                                     cfg.isolated_radius_m, cfg.isolated_min_neighbours)
        scene = scene[np.linalg.norm(scene - mid, axis=1) < reach]
    nan = np.full(n, np.nan)
    comp: dict[str, np.ndarray] = {}
    # ---- stage A: pose-only terms and gates, all N candidates (no point cloud needed)
    comp["raw"] = raw_given
    comp["swept"] = (np.arange(n) >= n_given).astype(np.float64)
    comp["radial_dist_m"] = radial_distance(t, centroid, axis) if n else np.zeros(0)
    comp["radial"] = np.exp(-comp["radial_dist_m"] ** 2 / (2 * cfg.sigma_radial_m**2))
    theta = approach_angle(R[:, :, 0], reference) if n else np.zeros(0)
    comp["angle"] = angle_score(theta, theta_ideal, np.radians(cfg.sigma_angle_deg))
    comp["tilt_deg"] = np.degrees(np.abs(theta - theta_ideal))
    axial, lateral = centroid_offsets(t, c_mass, axis) if n else (np.zeros(0), np.zeros(0))
    comp["axial_offset_m"], comp["lateral_offset_m"] = axial, lateral
    comp["centroid"] = centroid_score(axial, lateral, cfg.sigma_centroid_m)
    fail: dict[str, np.ndarray] = {k: np.zeros(n, dtype=bool) for k in GATES}
    fail["width"] = (w > g.stroke_m + 1e-9) | (w < g.min_width_m)
    fail["tilt"] = comp["tilt_deg"] > cfg.gates.max_tilt_deg
    fail["centroid_offset"] = np.hypot(axial, lateral) > cfg.gates.max_centroid_offset_m
    wts = cfg.weights.as_array()
    w_anti, w_q = wts[COMPONENTS.index("anti")], wts[COMPONENTS.index("q")]
    # a swept pose's raw score waits for its pad contacts (stage B); until then it is bounded by its best value
    pending = np.isnan(comp["raw"])
    raw_bound = np.where(pending, 1.0 if wts[COMPONENTS.index("raw")] >= 0 else 0.0, comp["raw"])
    dropped = np.zeros(n, dtype=bool)  # swept poses the pads do not hold: not candidates (side_sweep_raw)

    def partial_of(raw: np.ndarray, sel: slice | np.ndarray) -> np.ndarray:
        out = np.zeros(len(raw))
        for name in ("raw", "radial", "angle", "centroid"):
            out = out + wts[COMPONENTS.index(name)] * (raw if name == "raw" else comp[name][sel])
        return out

    partial_a = partial_of(raw_bound, slice(None))
    upper = partial_a + max(w_anti, 0.0) + max(w_q, 0.0)  # S_anti, S_Q in [0, 1]
    ok_a = ~(fail["width"] | fail["tilt"] | fail["centroid_offset"])

    # ---- stage B (lazy): contacts, collisions, S_anti, Q1 bound; stage C (lazy): exact Q1
    rho = cfg.torque_length_m if cfg.torque_length_m is not None else max(float(geometry.radius), 0.005)
    q_ref = q1_reference(mu=cfg.friction_mu, n_edges=cfg.cone_edges, torque_length_m=rho,
                         patch_radius_m=g.contact_patch_radius_m)
    contacts = np.full((n, 2, 3), np.nan)
    contact_normals = np.full((n, 2, 3), np.nan)
    for key in ("anti", "theta_n_deg", "n_between", "q1", "observed_contacts"):
        comp[key] = nan.copy()
    gate_inferred = contact_observed is not None and (
        cfg.gates.inferred_contacts == "always"
        or (cfg.gates.inferred_contacts == "low_quality" and model_quality != "good")
    )
    reason = np.full(n, "not_computed", dtype=object)
    wrenches = np.zeros((n, 2 * (cfg.cone_edges + 2), 6))
    done_b = np.zeros(n, dtype=bool)
    ok_b = np.zeros(n, dtype=bool)  # passed every gate but Q1, Q1 still to compute
    prepared: list[CollisionScene] = []  # the scene for the collision gate, prepared once on first use

    def stage_b(idx: np.ndarray) -> None:
        if idx.size == 0:
            return
        sw = pending[idx]
        if sw.any():  # the swept poses' contact depths, as side_sweep_poses computes them
            s_i = idx[sw]
            d[s_i] = contact_depths(pts, R[s_i], t[s_i], w[s_i], g, cfg.side_sweep.depth_range_m,
                                    cfg.side_sweep.palm_margin_m, table)
        Ri, ti, wi, di = R[idx], t[idx], w[idx], d[idx]
        con = jaw_contacts(pts, nrm, Ri, ti, wi, di, g)
        if sw.any():
            keep, raw_s = side_sweep_raw(JawContacts(con.points[sw], con.normals[sw], con.valid[sw],
                                                     con.n_between[sw]), Ri[sw], cfg.side_sweep)
            comp["raw"][idx[sw]] = np.where(keep, raw_s, np.nan)
            dropped[idx[sw][~keep]] = True
            pending[idx[sw]] = False
            ok_a[idx[sw][~keep]] = False
            partial_a[idx[sw]] = partial_of(np.where(keep, raw_s, 0.0), idx[sw])
        contacts[idx], contact_normals[idx] = con.points, con.normals
        comp["n_between"][idx] = con.n_between
        anti, theta_n = antipodal_score(con.normals, Ri[:, :, 1], cfg.friction_mu)
        comp["anti"][idx], comp["theta_n_deg"][idx] = anti, np.degrees(theta_n)
        fail["no_contact"][idx] = ~con.valid
        if contact_observed is not None:
            pts_c = np.nan_to_num(con.points.reshape(-1, 3))
            seen = np.asarray(contact_observed(pts_c), dtype=bool).reshape(-1, 2) & con.valid[:, None]
            comp["observed_contacts"][idx] = seen.sum(axis=1)
            if gate_inferred:
                fail["inferred_contacts"][idx] = con.valid & ~seen.any(axis=1)
        if cfg.gates.reject_collisions:
            if not prepared:
                prepared.append(collision_scene(scene, table, cfg.table_clearance_m))
            # at the grasp and retreated along its approach path (a grasp that hits at one pose is not tested further)
            hit = gripper_path_collides(
                prepared[0], Ri, ti, wi, di, g, table, retreats_m=(0.0, *cfg.gates.approach_path_m),
                table_clearance_m=cfg.table_clearance_m, min_collision_points=cfg.min_collision_points,
                margin_m=0.5 * np.sqrt(3) * cfg.collision_voxel_m,
            )
            fail["collision"][idx] = hit
        q = comp["q1"]
        q[idx[~con.valid]] = 0.0
        reason[idx[~con.valid]] = "no_contact"
        zero = con.valid & ~line_in_friction_cones(con.points, con.normals, cfg.friction_mu)
        q[idx[zero]] = 0.0
        reason[idx[zero]] = "outside_friction_cone"
        live = idx[np.isnan(q[idx])]
        if live.size:
            wrenches[live] = soft_finger_wrenches(
                contacts[live], contact_normals[live], c_mass, mu=cfg.friction_mu, n_edges=cfg.cone_edges,
                torque_length_m=rho, patch_radius_m=g.contact_patch_radius_m, tangent_hint=R[live, :, 2],
            )
        s_q_up = np.where(np.isnan(q[idx]), np.clip(q1_upper_bound(wrenches[idx]) / q_ref, 0.0, 1.0), 0.0)
        upper[idx] = partial_a[idx] + w_anti * anti + max(w_q, 0.0) * s_q_up
        done_b[idx] = True
        gated = ok_a[idx] & ~fail["no_contact"][idx] & ~fail["collision"][idx] & ~fail["inferred_contacts"][idx]
        ok_b[idx] = gated & np.isnan(q[idx])
        if cfg.gates.reject_q1_zero:
            fail["q1_zero"][idx] = q[idx] == 0.0

    def stage_c(idx: np.ndarray) -> None:
        comp["q1"][idx], reason[idx] = ferrari_canny_q1(wrenches[idx])
        ok_b[idx] = False
        if cfg.gates.reject_q1_zero:
            fail["q1_zero"][idx] = comp["q1"][idx] <= 0.0

    def final_of(idx: np.ndarray) -> np.ndarray:
        s_q = np.clip(comp["q1"][idx] / q_ref, 0.0, 1.0) if q_ref > 0 else np.zeros(len(idx))
        return partial_a[idx] + w_anti * comp["anti"][idx] + w_q * s_q

    # Stage B's results for a candidate do not depend on which others share the call (pads, depth, collisions and
    # wrenches are each computed per pose), so the ranking's next batches are computed ahead in one call — a window
    # of batches (two first: most objects need two) that doubles up to _STAGE_B_AHEAD — and every array stage B
    # writes is put back at once; a batch's results are written when the ranking reaches it, exactly as if stage B
    # ran on it then (never reached: dropped).
    state = [d, comp["raw"], dropped, pending, ok_a, partial_a, contacts, contact_normals, wrenches, reason, upper,
             done_b, ok_b, *(comp[k] for k in ("n_between", "anti", "theta_n_deg", "q1", "observed_contacts")),
             *(fail[k] for k in ("no_contact", "inferred_contacts", "collision", "q1_zero"))]
    ahead: dict[str, Any] = {"start": 0, "stop": 0, "after": [], "batches": min(2, _STAGE_B_AHEAD)}

    def stage_b_at(order: np.ndarray, pos: int, size: int) -> None:
        """Stage B on ``order[pos: pos + size]``, from the window computed ahead (computing the next one if needed)."""
        idx = order[pos: pos + size]
        if idx.size == 0:
            return
        if not ahead["start"] <= pos < pos + idx.size <= ahead["stop"]:
            stop = min(len(order), pos + ahead["batches"] * size)
            win = order[pos: stop]
            before = [a[win] for a in state]
            stage_b(win)
            ahead.update(start=pos, stop=stop, after=[a[win] for a in state],
                         batches=min(2 * ahead["batches"], _STAGE_B_AHEAD))
            for a, b in zip(state, before, strict=True):
                a[win] = b
        lo = pos - ahead["start"]
        for a, b in zip(state, ahead["after"], strict=True):
            a[idx] = b[lo: lo + idx.size]

    if cfg.top_k is None:
        stage_b(np.arange(n))
        stage_c(np.nonzero(ok_b)[0])
    else:
        order_a = np.nonzero(ok_a)[0]
        order_a = order_a[np.lexsort((order_a, -upper[order_a]))]
        pos_a = 0
        finals: list[float] = []
        batch_b = max(16, 4 * cfg.q1_batch)
        while True:
            thr = np.sort(finals)[::-1][cfg.top_k - 1] if len(finals) >= cfg.top_k else -np.inf
            next_a = upper[order_a[pos_a]] if pos_a < len(order_a) else -np.inf
            pool = np.nonzero(ok_b)[0]
            next_b = upper[pool].max() if pool.size else -np.inf
            if max(next_a, next_b) == -np.inf or thr > max(next_a, next_b):
                break
            if next_b >= next_a:
                pick = pool[np.lexsort((pool, -upper[pool]))][: max(1, cfg.q1_batch)]
                stage_c(pick)
                passed_now = pick[comp["q1"][pick] > 0] if cfg.gates.reject_q1_zero else pick
                finals.extend(final_of(passed_now).tolist())
            else:
                stage_b_at(order_a, pos_a, batch_b)
                pos_a += batch_b

    if dropped.any():  # as side_sweep_grasps: swept poses whose pads do not hold the object are no candidates
        keep_i = np.flatnonzero(~dropped)
        grasps = GraspGroup(grasps.array[keep_i], frame=grasps.frame)
        comp = {k: v[keep_i] for k, v in comp.items()}
        fail = {k: v[keep_i] for k, v in fail.items()}
        reason, contacts, contact_normals = reason[keep_i], contacts[keep_i], contact_normals[keep_i]
        partial_a, upper, ok_a, done_b = partial_a[keep_i], upper[keep_i], ok_a[keep_i], done_b[keep_i]
        d = d[keep_i]
        n = len(keep_i)
    if n > n_given:  # the swept poses' score and depth columns: their raw score and contact depth where computed
        known = (comp["swept"] == 1) & np.isfinite(comp["raw"])  # (0 where not: a GraspGroup holds no NaN)
        grasps.scores = np.where(known, comp["raw"], grasps.scores)
        grasps.depths[:] = np.where(known, d, grasps.depths)
    comp["q"] = np.clip(comp["q1"] / q_ref, 0.0, 1.0) if q_ref > 0 else np.zeros(n)
    comp["final"] = partial_a + w_anti * comp["anti"] + w_q * comp["q"]
    comp["upper_bound"] = upper
    passed = (ok_a & done_b & ~fail["no_contact"] & ~fail["collision"] & np.isfinite(comp["q1"]) & ~fail["q1_zero"]
              & ~fail["inferred_contacts"])
    idx = np.nonzero(passed)[0]
    order = idx[np.lexsort((idx, -comp["final"][idx]))]
    return ScoredGrasps(
        grasps=grasps, components=comp, failures=fail, q1_reason=reason, order=order,
        contacts=contacts, contact_normals=contact_normals, ideal_mode=mode, weights=cfg.weights,
    )


_STAGE_B_AHEAD = 8
"""At most this many of the ranking's stage-B batches are computed in one call (see ``stage_b_at`` in
:func:`score_grasps`; 1: one batch at a time)."""


class GraspRefiner:
    """Holds a :class:`RefineConfig`; ``refiner(grasps, cloud, geometry, ...)`` scores them."""

    def __init__(self, cfg: RefineConfig | None = None) -> None:
        self.cfg = cfg or RefineConfig()

    def __call__(
        self,
        grasps: GraspGroup,
        cloud: PointCloud,
        geometry: ObjectGeometry,
        *,
        scene_points: np.ndarray | None = None,
        table: TablePlane | None = None,
        com: np.ndarray | None = None,
    ) -> ScoredGrasps:
        return score_grasps(grasps, cloud, geometry, self.cfg, scene_points=scene_points, table=table, com=com)
