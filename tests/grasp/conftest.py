"""Shared tiny scenes for the grasp tests (camera frame: y down, table at y = 0.10 m)."""

from __future__ import annotations

import pytest

from transgrasp.geometry import fit_object_frame
from transgrasp.grasp.analytic import CylinderScene, cylinder_scene


@pytest.fixture(scope="session")
def cyl() -> CylinderScene:
    return cylinder_scene(radius_m=0.03, height_m=0.10, n_theta=48, n_axial=40)


@pytest.fixture(scope="session")
def cyl_geometry(cyl: CylinderScene):
    return fit_object_frame(cyl.cloud, up_hint=cyl.table.normal)
