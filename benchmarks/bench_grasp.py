"""Grasp scoring: 1,000 candidates end to end with Q1, against one soft-finger ConvexHull per candidate.

Run as a script (``python benchmarks/bench_grasp.py [--out FILE]``). The scene is the analytic
half-cylinder on a table (0.5 mm noise, k-NN normals); the 1,000 candidates come from the
antipodal sampler. Figures (median of repeats, this machine, single process):

* ``fast_ms_per_1000``: ``score_grasps`` with cheap terms and gates first and exact Q1 only
  where it can change the top ``top_k`` (branch and bound on ``S_Q ≤ min_u h(u)``);
* ``exhaustive_ms_per_1000``: the same with exact Q1 for every candidate passing the cheap gates;
* ``plain_loop_ms_per_1000``: a Python loop building one candidate's soft-finger wrenches and its
  ``scipy.spatial.ConvexHull`` at a time (contacts precomputed, i.e. the hull cost alone), scipy's
  default qhull options; ``plain_loop_q0_ms_per_1000`` the same with our ``Q0`` option;
* ``top_k_identical``: the fast top-k (indices, order, scores) equals the exhaustive one;
* ``sampler_ms`` / ``sampler_cpu_ms``: producing the 1,000 candidates (``sample_antipodal_grasps``: contact depths,
  pad contacts and collisions of up to 6,000 swept poses), median wall and CPU (process) time.
"""

from __future__ import annotations

import contextlib
import statistics
import time
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from _common import parse_out, peak_rss_mb, time_it, write
from transgrasp.geometry import PointCloud, fit_object_frame, knn_normals
from transgrasp.grasp import RefineConfig, SamplerConfig, cylinder_scene, sample_antipodal_grasps, score_grasps
from transgrasp.grasp.contacts import jaw_contacts
from transgrasp.grasp.quality import soft_finger_wrenches


def run() -> dict[str, Any]:
    sc = cylinder_scene(noise_m=0.0005, n_theta=64, n_axial=50, seed=0)
    cloud = PointCloud(sc.cloud.points, knn_normals(sc.cloud.points).astype(np.float64))
    geo = fit_object_frame(cloud, up_hint=sc.table.normal)
    sampler = SamplerConfig(n_seeds=2048, n_approaches=16, max_candidates=1000, max_evaluated=6000)

    def sample() -> Any:
        return sample_antipodal_grasps(cloud, sampler, scene_points=sc.scene_points, table=sc.table, geometry=geo)

    cands = sample()
    cpu_s = []
    for _ in range(3):
        c0 = time.process_time()
        sample()
        cpu_s.append(time.process_time() - c0)
    t_sample = time_it(sample, repeats=3, warmup=0)
    n = len(cands)
    k = 10
    fast_cfg, full_cfg = RefineConfig(top_k=k), RefineConfig(top_k=None)

    def fast() -> Any:
        return score_grasps(cands, cloud, geo, fast_cfg, scene_points=sc.scene_points, table=sc.table)

    def full() -> Any:
        return score_grasps(cands, cloud, geo, full_cfg, scene_points=sc.scene_points, table=sc.table)

    t_fast = time_it(fast, repeats=5)
    t_full = time_it(full, repeats=3)
    a, b = fast(), full()
    same = bool(np.array_equal(a.order[:k], b.order[:k])
                and np.array_equal(a.components["final"][a.order[:k]], b.components["final"][b.order[:k]]))
    con = jaw_contacts(cloud.points, cloud.normals, cands.rotations, cands.translations, cands.widths, cands.depths,
                       fast_cfg.gripper)
    ok = np.nonzero(con.valid)[0]
    R = cands.rotations

    def plain(options: str | None = None) -> None:
        for i in ok:
            w = soft_finger_wrenches(con.points[i:i + 1], con.normals[i:i + 1], geo.centroid, mu=0.5, n_edges=8,
                                     torque_length_m=geo.radius, patch_radius_m=0.005, tangent_hint=R[i:i + 1, :, 2])
            with contextlib.suppress(QhullError):
                ConvexHull(w[0], qhull_options=options)

    t_plain = time_it(plain, repeats=2, warmup=0)
    t_plain_q0 = time_it(lambda: plain("Q0"), repeats=2, warmup=0)
    per = 1000.0 / n
    hulls_fast = int(np.sum((a.q1_reason != "not_computed") & (a.q1_reason != "no_contact")
                            & (a.q1_reason != "outside_friction_cone")))
    return {
        "n_candidates": n,
        "top_k": k,
        "fast_ms_per_1000": round(t_fast["median_s"] * 1e3 * per, 2),
        "fast_candidates_per_s": round(n / t_fast["median_s"], 1),
        "exhaustive_ms_per_1000": round(t_full["median_s"] * 1e3 * per, 2),
        "plain_loop_ms_per_1000": round(t_plain["median_s"] * 1e3 * 1000.0 / max(len(ok), 1), 2),
        "plain_loop_candidates_per_s": round(len(ok) / t_plain["median_s"], 1),
        "plain_loop_q0_ms_per_1000": round(t_plain_q0["median_s"] * 1e3 * 1000.0 / max(len(ok), 1), 2),
        "exact_hulls_fast": hulls_fast,
        "passing_candidates": len(b.order),
        "top_k_identical": same,
        "sampler_ms": round(t_sample["median_s"] * 1e3, 2),
        "sampler_cpu_ms": round(statistics.median(cpu_s) * 1e3, 2),
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }


def main() -> None:
    out = parse_out("grasp")
    write(out, run())


if __name__ == "__main__":
    main()
