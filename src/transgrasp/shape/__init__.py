"""One-view object models: solids of revolution (and, as a fallback, upright boxes) fitted from a mask, the
support plane and the camera.

The model replaces the sensor's glass depth (mostly missing or seen-through) as the foundation of the
grasp: it gives the object frame (axis, centre), the completed surface all around with normals, its
depth and normals rendered into the image, and a fit quality the safety gates can use.
"""

from transgrasp.shape.box import BoxModel, fit_standing_box
from transgrasp.shape.fit import PlaneLike, ShapeConfig, fit_object_model, fit_standing_revolution
from transgrasp.shape.lying import fit_lying_revolution
from transgrasp.shape.model import NoModel, ObjectModel, RevolutionModel, orthonormal_pair

__all__ = [
    "BoxModel",
    "NoModel",
    "ObjectModel",
    "PlaneLike",
    "RevolutionModel",
    "ShapeConfig",
    "fit_lying_revolution",
    "fit_object_model",
    "fit_standing_box",
    "fit_standing_revolution",
    "orthonormal_pair",
]
