"""Fuzzing the grasp stage: ``sample_antipodal_grasps`` and ``score_grasps`` on hostile clouds.

Random, degenerate and adversarial object clouds — empty, one point, collinear, duplicated,
planar, huge or tiny coordinates, NaN/inf, bad normals — with random tables, scene points and
centres of mass. Allowed outcomes: an InputError, an empty group, or finite candidates whose
scoring ends in a chosen grasp or a Refusal (1,000 cases per property).

The sampler runs with a small budget (16 seeds, 4 approaches, at most 128 evaluated poses) so a
case costs milliseconds; every code path of the full budget is still taken.
"""

from __future__ import annotations

import numpy as np
from fuzz_cases import FUZZ
from hypothesis import event, given
from hypothesis import strategies as st

from transgrasp.core import InputError
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud, TablePlane, fit_object_frame
from transgrasp.grasp import RefineConfig, Refusal, SamplerConfig, sample_antipodal_grasps, score_grasps

SAMPLER = SamplerConfig(n_seeds=16, n_approaches=4, max_evaluated=128, max_candidates=32)
REFINE = RefineConfig(top_k=2)
SHAPES = ("random", "empty", "one", "collinear", "duplicated", "planar", "cylinder", "cylinder", "sphere")
#: vessel-sized scales most of the time (so most cases reach the algorithms), hostile ones too
SCALES = (1e-9, 1e-4, 0.01, 0.03, 0.03, 0.05, 0.1, 1.0, 1e4, 1e300)


def rarely(value: object) -> st.SearchStrategy[bool]:
    """True in about one case in eight."""
    return st.integers(0, 7).map(lambda i: i == 0)


@st.composite
def clouds(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray | None]:
    """(N, 3) points and normals (or None) of one of the hostile shapes; may hold NaN/inf."""
    shape = draw(st.sampled_from(SHAPES))
    n = {"empty": 0, "one": 1}.get(shape, draw(st.integers(2, 9) if draw(rarely(True)) else st.integers(10, 64)))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from(SCALES))
    centre = np.array([0.0, 0.0, draw(st.sampled_from([0.5, 0.5, 0.5, 0.0, -0.5, 999.0]))])
    if shape == "collinear":
        pts = np.outer(rng.uniform(-1, 1, n), rng.normal(size=3))
    elif shape == "duplicated":
        pts = np.repeat(rng.normal(size=(1, 3)), n, axis=0)
    elif shape == "planar":
        pts = np.column_stack([rng.uniform(-1, 1, (n, 2)), np.zeros(n)])
    elif shape in ("cylinder", "sphere"):
        phi = rng.uniform(-np.pi / 2, np.pi / 2, n)  # the camera-facing half
        h = rng.uniform(-1, 1, n) if shape == "cylinder" else rng.uniform(-np.pi / 2, np.pi / 2, n)
        if shape == "cylinder":
            pts = np.column_stack([np.sin(phi), h, -np.cos(phi)])
        else:
            pts = np.column_stack([np.sin(phi) * np.cos(h), np.sin(h), -np.cos(phi) * np.cos(h)])
    else:
        pts = rng.uniform(-1, 1, (n, 3))
    pts = pts * scale + centre
    if n and draw(rarely(True)):
        bad = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e308]))
        pts[rng.integers(0, n, size=draw(st.integers(1, n)))] = bad
    valid = st.sampled_from(["camera", "outward", "outward", "random"])
    kind = draw(st.sampled_from(["none", "nan", "zero", "unnormalised"]) if draw(rarely(True)) else valid)
    if kind == "none":
        return pts, None
    with np.errstate(all="ignore"):
        if kind == "camera":
            normals = -pts
        elif kind == "outward":
            normals = pts - (pts.mean(axis=0) if n else 0.0)
        else:
            normals = rng.normal(size=(n, 3))
        norms = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = normals / np.where(norms > 0, norms, 1.0)
    if kind == "nan" and n:
        normals[0] = np.nan
    elif kind == "zero" and n:
        normals[0] = 0.0
    elif kind == "unnormalised":
        normals = normals * 2.0
    return pts, normals


tables = st.sampled_from(["none", "plane", "hostile", "none", "plane", "plane", "plane", "none"]).flatmap(
    lambda kind: st.none()
    if kind == "none"
    else st.tuples(
        st.sampled_from([(0.0, -1.0, 0.0), (0.0, -0.7, -0.7), (1.0, 0.0, 0.0), (0.0, 1e-12, 0.0)]),
        st.sampled_from([0.05, 0.0, -0.05, 0.6, 1e6]),
    )
    if kind == "plane"
    else st.tuples(
        st.lists(st.floats(-1e3, 1e3, allow_nan=False) | st.sampled_from([np.nan, np.inf, 0.0]), min_size=3,
                 max_size=3),
        st.floats(allow_nan=True, allow_infinity=True),
    )
)
scene_points = st.one_of(
    st.none(),
    st.builds(
        lambda seed, n, scale, bad: _scene(seed, n, scale, bad),
        st.integers(0, 2**32 - 1),
        st.integers(0, 200),
        st.sampled_from(SCALES),
        rarely(True),
    ),
)


def _scene(seed: int, n: int, scale: float, bad: bool) -> np.ndarray:
    pts = np.random.default_rng(seed).uniform(-1, 1, (n, 3)) * scale + [0, 0, 0.5]
    if bad and n:
        pts[0] = np.nan
    return pts


def _inputs(points, normals, table) -> tuple[PointCloud, TablePlane | None]:
    """The boundary the stage is called through: PointCloud and TablePlane check their own arrays."""
    cloud = PointCloud(points, normals, "cam")
    plane = None if table is None else TablePlane(np.asarray(table[0]), table[1], "cam")
    return cloud, plane


@FUZZ
@given(cloud=clouds(), table=tables, scene=scene_points)
def test_sampler_on_hostile_clouds(cloud, table, scene):
    try:
        pc, plane = _inputs(*cloud, table)
        grasps = sample_antipodal_grasps(pc, SAMPLER, scene_points=scene, table=plane)
    except InputError as exc:
        event(f"InputError: {str(exc)[:40]}")
        return
    event("candidates" if len(grasps) else "empty")
    assert isinstance(grasps, GraspGroup) and grasps.frame == "cam"
    assert np.all(np.isfinite(grasps.array)) and len(grasps) <= SAMPLER.max_candidates


def _geometry(cloud: PointCloud, draw: st.DrawFn) -> ObjectGeometry:
    """The fitted frame, or a hand-made one with hostile numbers."""
    if draw(st.integers(0, 2)):
        return fit_object_frame(cloud, min_points=draw(st.sampled_from([1, 10, 30])))
    hostile = draw(rarely(True))
    f = st.floats(allow_nan=True, allow_infinity=True) if hostile else st.floats(-1.0, 1.0)
    axis = np.array(draw(st.lists(f, min_size=3, max_size=3)))
    if not hostile:
        axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-6 else np.array([0.0, -1.0, 0.0])
    centre = cloud.points.mean(axis=0) if len(cloud) else np.zeros(3)
    return ObjectGeometry(
        centroid=centre + np.array(draw(st.lists(f, min_size=3, max_size=3))) * 0.01,
        axis=axis,
        radius=abs(draw(f)) * 0.05,
        height=abs(draw(f)) * 0.2,
        extents=np.array(draw(st.lists(f, min_size=3, max_size=3))),
        axis_method=draw(st.sampled_from(["normals", "pca"])),
    )


def _grasps_near(cloud: PointCloud, seed: int, n: int) -> GraspGroup:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )
    centre = cloud.points[rng.integers(0, len(cloud), n)] if len(cloud) else rng.normal(size=(n, 3))
    return GraspGroup.from_poses(R, centre, widths_m=rng.uniform(0, 0.2, n), scores=rng.random(n),
                                 depths_m=rng.uniform(0, 0.05, n))


@FUZZ
@given(cloud=clouds(), table=tables, scene=scene_points, data=st.data())
def test_score_grasps_on_hostile_clouds(cloud, table, scene, data):
    try:
        pc, plane = _inputs(*cloud, table)
        geometry = _geometry(pc, data.draw)
        if data.draw(st.booleans()):
            grasps = sample_antipodal_grasps(pc, SAMPLER, scene_points=scene, table=plane, geometry=geometry)
        else:
            grasps = _grasps_near(pc, data.draw(st.integers(0, 2**32 - 1)), data.draw(st.integers(0, 8)))
        com = data.draw(st.none() | st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4))
        scored = score_grasps(grasps, pc, geometry, REFINE, scene_points=scene, table=plane,
                              com=None if com is None else np.asarray(com))
    except InputError as exc:
        event(f"InputError: {str(exc)[:40]}")
        return
    choice = scored.choose()
    event(f"{type(choice).__name__} of {'some' if len(grasps) else 'no'} candidates")
    assert isinstance(choice, (Grasp, Refusal))
    if isinstance(choice, Grasp):
        assert np.all(np.isfinite(choice.array))
        assert np.all(np.isfinite(scored.ranked(1).array))
