# Default synthetic-scene generator config (transgrasp synth --config configs/synth_default.yaml).
# Every key is a field of transgrasp.synth.config.SynthConfig (docstrings there).
scene:
  vessel_names: []
  fill_range:
  - 0.0
  - 0.9
  liquid_weights:
    none: 0.3
    clear: 0.3
    tinted: 0.3
    opaque: 0.1
  glass_ior_range:
  - 1.47
  - 1.52
  plastic_probability: 0.35
  plastic_ior_range:
  - 1.49
  - 1.59
  plastic_haze_range:
  - 0.0
  - 0.03
  base_probability: 0.35
  base_height_m:
  - 0.005
  - 0.025
  cap_probability: 0.5
  graduation_probability: 0.4
  lying_probability: 0.15
  clutter_vessels:
  - 3
  - 8
  clutter_distractors:
  - 1
  - 4
  single_spread_m: 0.05
  clutter_spread_m: 0.16
  settle_seconds: 2.0
  camera_distance_m:
  - 0.35
  - 1.0
  camera_elevation_deg:
  - 20.0
  - 75.0
  look_at_height_m: 0.04
  table_textures:
  - plain
  - wood
  - tiles
  - printed
  - cloth
  table_half_size_m: 1.5
  wall_probability: 0.5
  texture_size: 256
  light_kelvin_range:
  - 3000.0
  - 7000.0
  env_scale_range:
  - 0.3
  - 1.2
  panel_radiance_range:
  - 2.0
  - 8.0
  lab:
    enabled: true
    bench_materials:
      laminate: 0.35
      white: 0.2
      epoxy: 0.15
      steel: 0.15
      wood: 0.15
    laminate_albedo_range:
    - 0.35
    - 0.75
    white_albedo_range:
    - 0.75
    - 0.93
    epoxy_albedo_range:
    - 0.03
    - 0.18
    steel_albedo_range:
    - 0.55
    - 0.85
    matte_alpha_range:
    - 0.08
    - 0.5
    epoxy_alpha_range:
    - 0.01
    - 0.12
    steel_alpha_range:
    - 0.03
    - 0.3
    texels_per_m_range:
    - 150.0
    - 600.0
    bench_edge_share: 0.5
    bench_edge_margin_m: 0.1
    bench_width_m:
    - 1.2
    - 2.6
    bench_height_m:
    - 0.72
    - 0.95
    bench_thickness_m:
    - 0.02
    - 0.05
    wall_distance_m:
    - 1.5
    - 4.5
    room_objects:
    - 2
    - 7
    room_object_distance_m:
    - 1.0
    - 4.0
    windows:
    - 0
    - 2
    window_radiance_range:
    - 4.0
    - 20.0
    env_window_probability: 0.7
render:
  variant: llvm_ad_rgb
  fallback_variant: scalar_rgb
  spp: 64
  max_depth: 12
  rr_depth: 3
  firefly_filter: true
  firefly_ratio: 4.0
  caustics: false
  backdrop_indirect: false
  glass_denoise_strength: 0.0
  glass_denoise_margin_px: 12.0
camera:
  exposure_ev_range:
  - -0.7
  - 0.7
  auto_exposure_target: 0.18
  white_balance_range:
  - 0.85
  - 1.15
  shot_noise_range:
  - 0.0
  - 0.01
  read_noise_range:
  - 0.0
  - 0.006
  blur_sigma_px_range:
  - 0.0
  - 0.7
  jpeg_quality_range:
  - 70
  - 98
  jpeg_probability: 0.7
  saturation_range:
  - 0.75
  - 1.1
sensor:
  baseline_m: 0.05
  focal_px_640: 385.0
  subpixel_std: 0.07
  min_texture: 0.012
  glass_drop_base: 0.02
  fresnel_gain: 0.3
  grazing_deg: 80.0
  grazing_width_deg: 6.0
  correlation_px_640: 9.0
  lr_gain: 1.0
  lr_max: 0.06
  weak_texture_noise_gain: 0.5
  capture_variation: 0.2
  refraction_decorrelation_m: 0.12
  see_through_weight: 0.92
  wall_return_std_m: 0.003
  edge_flying_prob: 0.5
  edge_jump_m: 0.03
  small_hole_rate: 0.001
  max_range_m: 3.0
  min_range_m: 0.17
depth_scale: 1000.0
