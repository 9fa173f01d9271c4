"""Grasp stage: antipodal candidates, format adapters, geometry–physics scores, gates, calibration.

Typical use (camera frame)::

    cloud = PointCloud(points, normals)                   # one object's visible points
    geometry = fit_object_frame(cloud, up_hint=table.normal)
    candidates = sample_antipodal_grasps(cloud, scene_points=scene, table=table)   # or adapters
    scored = score_grasps(candidates, cloud, geometry, RefineConfig(), scene_points=scene, table=table)
    choice = scored.choose()                              # Grasp, or Refusal(reasons)
"""

from transgrasp.geometry import TablePlane
from transgrasp.grasp.adapters import (
    CGN_GRIPPER_DEPTH_M,
    from_contact_graspnet_poses,
    from_graspnet,
    load_contact_graspnet_npz,
    to_contact_graspnet_poses,
)
from transgrasp.grasp.analytic import CylinderScene, cylinder_scene, transform_scene
from transgrasp.grasp.com import com_on_axis, vessel_com
from transgrasp.grasp.contacts import JawContacts, jaw_contacts
from transgrasp.grasp.gripper import (
    GripperConfig,
    count_points_between_fingers,
    gripper_collides,
    gripper_collisions,
)
from transgrasp.grasp.refine import (
    COMPONENTS,
    GATES,
    GateConfig,
    GraspRefiner,
    RefineConfig,
    Refusal,
    ScoredGrasps,
    ScoreWeights,
    normalise_scores,
    score_grasps,
)
from transgrasp.grasp.sampler import (
    AntipodalSampler,
    SamplerConfig,
    SideSweepConfig,
    drop_isolated_points,
    sample_antipodal_grasps,
    side_sweep_grasps,
)

__all__ = [
    "CGN_GRIPPER_DEPTH_M",
    "COMPONENTS",
    "GATES",
    "AntipodalSampler",
    "CylinderScene",
    "GateConfig",
    "GraspRefiner",
    "GripperConfig",
    "JawContacts",
    "RefineConfig",
    "Refusal",
    "SamplerConfig",
    "ScoreWeights",
    "ScoredGrasps",
    "SideSweepConfig",
    "TablePlane",
    "com_on_axis",
    "count_points_between_fingers",
    "cylinder_scene",
    "drop_isolated_points",
    "from_contact_graspnet_poses",
    "from_graspnet",
    "gripper_collides",
    "gripper_collisions",
    "jaw_contacts",
    "load_contact_graspnet_npz",
    "normalise_scores",
    "sample_antipodal_grasps",
    "score_grasps",
    "side_sweep_grasps",
    "to_contact_graspnet_poses",
    "transform_scene",
    "vessel_com",
]
