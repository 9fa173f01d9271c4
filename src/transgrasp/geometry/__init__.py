"""Camera geometry: back-projection, projection, normals, object frames, the support plane."""

from transgrasp.geometry.fitting import (
    ObjectGeometry,
    PointCloud,
    axis_from_normals,
    axis_line_from_normals,
    fit_circle,
    fit_object_frame,
    fit_plane_ransac,
    pca_frame,
)
from transgrasp.geometry.normals import knn_normals, normals_from_depth, orient_toward
from transgrasp.geometry.plane import TablePlane
from transgrasp.geometry.projection import backproject, check_mask, pixel_grid, project

__all__ = [
    "ObjectGeometry",
    "PointCloud",
    "TablePlane",
    "axis_from_normals",
    "axis_line_from_normals",
    "backproject",
    "check_mask",
    "fit_circle",
    "fit_object_frame",
    "fit_plane_ransac",
    "knn_normals",
    "normals_from_depth",
    "orient_toward",
    "pca_frame",
    "pixel_grid",
    "project",
]
