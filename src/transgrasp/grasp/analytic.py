"""Analytic test scenes: the camera-facing half of a cylinder standing (or lying) on a table.

Used by the tests and the benchmark, and handy for trying the grasp stage without a dataset.

Convention
----------
Camera frame (OpenCV: x right, y down, z forward). The table is the plane ``y = table_y_m``
(below the camera axis) with up = −y, unless the scene is built with ``T_cam_scene``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.geometry import PointCloud, TablePlane

__all__ = ["CylinderScene", "cylinder_scene", "transform_scene"]


@dataclass(frozen=True)
class CylinderScene:
    """A visible half-cylinder on a table.

    Attributes:
        cloud: the object's visible points and outward normals.
        scene_points: object + table points (P, 3).
        table: the table plane.
        centre: (3,) true centroid; axis: (3,) true unit axis (up); radius_m, height_m: true sizes.
    """

    cloud: PointCloud
    scene_points: np.ndarray
    table: TablePlane
    centre: np.ndarray
    axis: np.ndarray
    radius_m: float
    height_m: float


def cylinder_scene(
    *,
    radius_m: float = 0.03,
    height_m: float = 0.10,
    distance_m: float = 0.6,
    table_y_m: float = 0.10,
    lying: bool = False,
    n_theta: int = 48,
    n_axial: int = 40,
    noise_m: float = 0.0,
    table_points: int = 400,
    seed: int = 0,
) -> CylinderScene:
    """Points on the camera-facing half of a cylinder standing (or lying along x) on the table.

    The camera looks along +z; the cylinder's axis is at ``z = distance_m``. ``noise_m`` adds
    Gaussian noise to the points (normals stay analytic).
    """
    if radius_m <= 0 or height_m <= 0 or n_theta < 4 or n_axial < 2:
        raise InputError("cylinder_scene needs radius_m, height_m > 0, n_theta >= 4 and n_axial >= 2")
    rng = np.random.default_rng(seed)
    theta = np.linspace(np.pi, 2 * np.pi, n_theta)  # cos from −1 to 1, sin ≤ 0: the half facing the camera
    s = np.linspace(-height_m / 2, height_m / 2, n_axial)
    T, S = np.meshgrid(theta, s)
    up = np.array([0.0, -1.0, 0.0])
    if lying:
        axis = np.array([1.0, 0.0, 0.0])
        centre = np.array([0.0, table_y_m - radius_m, distance_m])
        # cross-section in the y-z plane, from the lower front (toward the camera) over the top
        ang = np.linspace(0.6 * np.pi, 1.5 * np.pi, n_theta)
        A, S = np.meshgrid(ang, s)
        radial = np.stack([np.zeros_like(A), np.sin(A), np.cos(A)], -1)
        pts = centre + S[..., None] * axis + radius_m * radial
        nrm = radial
    else:
        axis = up
        centre = np.array([0.0, table_y_m - height_m / 2, distance_m])
        radial = np.stack([np.cos(T), np.zeros_like(T), np.sin(T)], -1)
        pts = centre + S[..., None] * axis + radius_m * radial
        nrm = radial
    pts = pts.reshape(-1, 3)
    nrm = nrm.reshape(-1, 3)
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    if noise_m > 0:
        pts = pts + rng.normal(0.0, noise_m, pts.shape)
    table = TablePlane(up, table_y_m)
    tx = rng.uniform(-0.15, 0.15, table_points)
    tz = rng.uniform(distance_m - 0.15, distance_m + 0.15, table_points)
    tab = np.stack([tx, np.full(table_points, table_y_m), tz], 1)
    # the object hides the table behind it: drop table points inside the cylinder's footprint
    foot = np.linalg.norm(tab[:, [0, 2]] - centre[[0, 2]], axis=1) < radius_m if not lying else (
        (np.abs(tab[:, 0] - centre[0]) < height_m / 2) & (np.abs(tab[:, 2] - centre[2]) < radius_m)
    )
    scene = np.concatenate([pts, tab[~foot]], axis=0)
    return CylinderScene(PointCloud(pts, nrm), scene, table, centre, axis, radius_m, height_m)


def transform_scene(scene: CylinderScene, T: RigidTransform) -> CylinderScene:
    """The same scene expressed through ``T`` (``T.from_frame`` must be the cloud's frame)."""
    cloud = scene.cloud.transformed(T)
    return CylinderScene(
        cloud, T.apply(scene.scene_points), scene.table.transformed(T), T.apply(scene.centre[None])[0],
        T.apply_vectors(scene.axis[None])[0], scene.radius_m, scene.height_m,
    )
