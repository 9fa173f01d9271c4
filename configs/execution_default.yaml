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
  - 0.0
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
