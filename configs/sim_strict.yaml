# Strict twin trials: gentle 5 N grip, slip <= 2 mm (the floor above MuJoCo's creep), placed within 5 deg.
# transgrasp trials --config configs/sim_strict.yaml
trial:
  world:
    physics:
      timestep_s: 0.002
      cone: elliptic
      impratio: 10.0
      solver_iterations: 50
      integrator: implicitfast
      gravity_ms2: 9.81
    gripper:
      stroke_m: 0.09
      pad_friction: 0.8
      pad_torsional_m: 0.004
      pad_rolling_m: 0.0001
      pad_solimp:
      - 0.99
      - 0.999
      - 0.001
      - 0.5
      - 2.0
      pad_length_m: 0.04
      tip_depth_m: 0.02
      pad_height_m: 0.022
      pad_thickness_m: 0.004
      finger_mass_kg: 0.05
      base_mass_kg: 0.6
      grip_force_n: 20.0
      grip_kp_n_per_m: 4000.0
      finger_damping_ns_per_m: 4.0
      weld_timeconst_s: 0.01
    table:
      half_size_m:
      - 0.6
      - 0.6
      friction: 0.5
    with_gripper: true
    with_visual: true
  execution:
    limits:
      max_velocity_mps: 0.5
      max_acceleration_mps2: 1.0
      max_jerk_mps3: 10.0
      max_angular_velocity_radps: 1.0
      max_angular_acceleration_radps2: 2.0
      max_angular_jerk_radps3: 10.0
    plan:
      pregrasp_distance_m: 0.1
      lift_m: 0.3
      hold_s: 3.0
      transport_m: 0.2
      transport_direction_base:
      - 0.0
      - 1.0
      place_clearance_m: 0.003
      retreat_m: 0.1
      approach_velocity_mps: 0.1
      close_s: 0.5
      release_s: 0.5
      settle_s: 0.2
      grip_force_n: 20.0
      open_width_m: null
    workspace:
      table_height_m: 0.0
      min_clearance_m: 0.0
      base_position_m:
      - -0.45
      - 0.0
      - 0.0
      max_reach_m: 0.85
      min_reach_m: 0.1
    tool:
      flange_to_tcp_m: 0.105
    hand_eye:
      mode: eye_in_hand
      translation_m:
      - 0.0
      - -0.06
      - 0.03
      quaternion_wxyz:
      - 1.0
      - 0.0
      - 0.0
      - 0.0
    slosh:
      damping_ratio: 0.03
      margin_m: 0.005
      limit_acceleration: true
      settle_s: 2.0
  criteria:
    grasp_slip_mm: 2.0
    transport_slip_mm: 2.0
    min_lift_fraction: 0.8
    min_transport_fraction: 0.8
    place_tilt_deg: 5.0
    still_window_s: 1.0
    still_speed_ms: 0.005
    still_angular_rads: 0.1
    still_drift_mm: 2.0
    table_force_n: 15.0
    neighbour_push_mm: 20.0
    liquid_required_margin_m: 0.0
    slosh_damping_ratio: 0.03
    slosh_step_s: 0.002
  settle_after_s: 1.5
  max_sim_time_s: 40.0
  log_every_steps: 10
  grip_force_n: 5.0
  free_place: true
  slosh_check_plan: true
width: 640
height: 480
min_cloud_points: 50
max_scene_points: 20000
n_seeds: 512
max_scene_tries: 5
completion_weights: null
