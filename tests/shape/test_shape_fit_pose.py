"""Standing or lying: a lying model seen end-on (its axis along the line of sight) is not taken."""

from __future__ import annotations

import numpy as np
import pytest
from test_shape_revolution import K_D435, bench_view

from transgrasp.shape import NoModel, RevolutionModel, ShapeConfig, fit_lying_revolution, fit_object_model
from transgrasp.shape.fit import _sight_angle_deg


def _lying(axis: np.ndarray, centre: np.ndarray, up: np.ndarray, r: float = 0.02, length: float = 0.12):
    return RevolutionModel(axis=axis, foot=centre - 0.5 * length * axis + r * up, heights_m=np.array([0.0, length]),
                           radii_m=np.array([r, r]), pose="lying")


def test_sight_angle_hand_computed() -> None:
    # bench z = 0 seen from a camera 0.4 m above it (up = -y in the camera frame is the bench normal here: the
    # camera looks along +z, horizontally); a model 1 m ahead: the line of sight along the bench is +z
    up = np.array([0.0, -1.0, 0.0])
    centre = np.array([0.0, 0.4, 1.0])
    along = _lying(np.array([0.0, 0.0, 1.0]), centre, up)
    across = _lying(np.array([1.0, 0.0, 0.0]), centre, up)
    oblique = _lying(np.array([np.sin(np.radians(30)), 0.0, np.cos(np.radians(30))]), centre, up)
    assert _sight_angle_deg(along, up) == pytest.approx(0.0, abs=1e-6)
    assert _sight_angle_deg(across, up) == pytest.approx(90.0, abs=1e-6)
    assert _sight_angle_deg(oblique, up) == pytest.approx(30.0, abs=1e-6)
    # straight below the camera there is no line of sight along the bench
    below = _lying(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.4, 0.0]), up)
    assert _sight_angle_deg(below, up) == 90.0


def test_a_lying_model_seen_end_on_is_not_taken() -> None:
    up, plane, centre = bench_view(40.0, 0.45)
    side = np.cross(up, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    sight = np.cross(side, up)  # along the bench, away from the camera
    true = _lying(sight, centre, up)
    mask = true.render(K_D435)[0] > 0
    lying = fit_lying_revolution(mask, K_D435, plane)
    assert isinstance(lying, RevolutionModel)
    assert _sight_angle_deg(lying, up) < 5.0  # the lying fit finds it end-on...
    # settings under which a lying model that fits at all wins over the standing one (whatever their IoUs)
    prefer_lying = {"good_iou": 1.6, "lying_iou_margin": -0.5, "fallback": "off"}
    off = fit_object_model(mask, K_D435, plane, cfg=ShapeConfig(lying_sight_deg=0.0, **prefer_lying))
    assert isinstance(off, RevolutionModel) and off.pose == "lying"
    best = fit_object_model(mask, K_D435, plane, cfg=ShapeConfig(**prefer_lying))
    assert isinstance(best, RevolutionModel) and best.pose == "standing"  # ... it is not taken
    # a lying model across the line of sight still wins under the same settings
    across = _lying(side, centre, up).render(K_D435)[0] > 0
    fit = fit_object_model(across, K_D435, plane, cfg=ShapeConfig(**prefer_lying))
    assert isinstance(fit, RevolutionModel) and fit.pose == "lying"


def test_no_standing_and_an_end_on_lying_model_gives_the_reasons() -> None:
    up, plane, centre = bench_view(40.0, 0.45)
    side = np.cross(up, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    mask = _lying(np.cross(side, up), centre, up).render(K_D435)[0] > 0
    # the standing model (108 mm tall) is refused as too short, the lying one (170 mm long) as end-on
    res = fit_object_model(mask, K_D435, plane, cfg=ShapeConfig(min_height_m=0.13))
    assert isinstance(res, NoModel)
    assert "standing:" in res.reason and "along the line of sight" in res.reason
