# Grasp stage defaults (transgrasp.grasp.config.GraspConfig). Lengths in metres, angles in degrees.
# The top-level gripper is used by both the sampler and the refiner.
gripper:
  stroke_m: 0.09
  min_width_m: 0.0
  finger_length_m: 0.06
  finger_width_m: 0.02
  finger_thickness_m: 0.01
  palm_depth_m: 0.09
  palm_width_m: 0.15
  palm_height_m: 0.06
  clearance_m: 0.005
  contact_patch_radius_m: 0.005
sampler:
  n_seeds: 256
  n_closing_per_seed: 2
  n_approaches: 12
  depth_range_m:
  - 0.005
  - 0.04
  palm_margin_m: 0.005
  friction_mu: 0.5
  cone_fraction: 0.8
  ray_radius_m: 0.003
  max_view_angle_deg: 90.0
  min_points_between: 5
  saturation_points: 60
  voxel_m: 0.003
  collision_voxel_m: 0.003
  max_candidates: 1000
  max_evaluated: 3000
  table_clearance_m: 0.002
  complete_by_symmetry: true
  seed: 0
refine:
  weights:
    raw: 0.1
    radial: 0.2
    angle: 0.25
    centroid: 0.2
    anti: 0.1
    q: 0.15
  sigma_radial_m: 0.01
  sigma_angle_deg: 12.0
  sigma_centroid_m: 0.015
  ideal: auto
  side_theta_ideal_deg: 90.0
  top_theta_ideal_deg: 180.0
  upright_tol_deg: 30.0
  friction_mu: 0.5
  cone_edges: 8
  torque_length_m: null
  top_k: 10
  q1_batch: 8
  voxel_m: 0.003
  collision_voxel_m: 0.003
  revolution_model: auto
  table_clearance_m: 0.002
  min_collision_points: 2
  gates:
    max_tilt_deg: 30.0
    max_centroid_offset_m: 0.03
    reject_q1_zero: true
    reject_collisions: true
