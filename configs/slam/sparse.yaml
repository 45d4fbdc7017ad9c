# 2D SLAM defaults for VL53L1X arrays at 2x2 or 1x1 zones per sensor.
# The same values are built in (tofslam.slam.config.family_defaults); a --config file needs only the keys it changes.
family: sparse
seed: 0
filter:
  min_range_m: 0.05
  max_hit_range_m: null
  cut_at_mode_reach: true
  free_space_reach_m: 1.0
  sigma_fail_hits: true
  drop_reach_smear_m: null
  min_z_m: -0.3
  max_z_m: 0.3
  voxel_size_m: 0.0
  max_free_rays_per_scan: 400
imu:
  gravity_time_constant_s: 20.0
  max_accel_deviation_ratio: 0.15
  use_accelerometer_velocity: true
  accel_noise_mps2: 1.0
  accel_bias_walk_mps2_per_sqrt_s: 0.02
  initial_velocity_sigma_mps: 0.3
  initial_accel_bias_sigma_mps2: 0.2
  max_gap_s: 0.1
  rest_bias_window_s: 0.0
  rest_max_rate_rad_s: 0.02
  rest_max_accel_std_mps2: 0.2
  yaw_bias_time_constant_s: 30.0
  estimator: ins
  gyro_noise_density_rad_s_sqrt_hz: 0.0001
  gyro_bias_walk_rad_s2_sqrt_hz: 2.0e-05
  map_yaw_sigma_deg: 0.0
  map_yaw_time_s: 10.0
  wind_sigma_mps: null
  wind_time_s: 2.0
  accel_noise_density_m_s2_sqrt_hz: 0.002
  accel_bias_walk_m_s3_sqrt_hz: 0.0004
  use_message_covariance: true
  level_window_s: 1.0
  initial_tilt_sigma_deg: 1.0
  initial_gyro_bias_sigma_rad_s: 0.001
  gap_accel_sigma_mps2: 2.0
  gap_rate_sigma_rad_s: 0.5
  max_speed_mps: 4.0
  drag_divergence_mps: 0.5
  fade_after_inconsistent: null
  drag_divergence_window_s: 2.0
  drag_divergence_chi2: 13.8
  vertical_velocity_sigma_mps: 0.5
  rotor_drag: true
  rotor_drag_unmatched: true
  rotor_drag_per_s: null
  rotor_drag_sigma_mps2: 0.03
  rotor_drag_window_s: 0.2
  rotor_drag_when: open_direction
scan:
  min_readings: 60
  min_duration_s: 0.15
  max_duration_s: 0.6
  min_hits: 5
surfaces:
  enabled: true
  max_link_distance_m: 0.5
  max_link_time_s: 0.6
  join_adjacent_zones: true
grid:
  resolution_m: 0.1
  hit_probability: 0.62
  miss_probability: 0.4
  min_probability: 0.1
  max_probability: 0.9
  unknown_probability: 0.5
  match_floor_probability: 0.1
  free_ray_stop_probability: 0.6
  no_target_spares_hits: true
submaps:
  num_scans: 40
matcher:
  occupied_space_weight: 1.0
  translation_weight: 2.0
  rotation_weight: 20.0
  max_iterations: 20
  degeneracy_ratio: 0.1
  degeneracy_from: gradient
  low_score: 0.45
  max_unmapped_share: 0.5
  max_innovation_chi2: 13.8
  wall_window_cells: 2
  skip_unknown: true
  position_sigma_m: 0.002
  yaw_sigma_deg: 0.5
  keep_matched_position: false
  free_space_weight: 0.0
  edge_hit_weight: 1.0
  edge_range_step_m: 0.3
  free_space_hit_margin_m: 0.2
  free_space_max_rays: 300
correlative:
  mode: auto
  linear_window_m: 0.2
  angular_window_deg: 8.0
  translation_delta_cost_weight: 0.1
  rotation_delta_cost_weight: 0.1
motion_filter:
  max_time_s: 5.0
  max_distance_m: 0.05
  max_angle_deg: 1.0
loop_closure:
  enabled: true
  sampling_ratio: 0.3
  max_distance_m: 1.5
  linear_window_m: 1.0
  angular_window_deg: 15.0
  min_score: 0.6
  branch_and_bound_depth: 6
  min_hits: 12
  skip_degenerate: true
  huber_k: 1.0
  translation_sigma_m: 0.05
  weak_direction_from: none
  max_weak_sigma_m: 0.5
  rotation_sigma_deg: 1.0
  split_yaw: true
  optimize_every_n_nodes: 30
  final_search_flagged: true
  final_linear_window_m: null
  unverified_after_s: 2.0
  unverified_gap_nodes: 2
  thin_below_hits: null
  thin_after_s: 4.0
  verified_max_residual_m: 0.15
  conflict_share: 0.5
  conflict_min_age_s: 10.0
  open_drift_m: 8.0
pose_graph:
  intra_translation_sigma_m: 0.05
  intra_rotation_sigma_deg: 0.3
  degenerate_sigma_m: 0.5
  odometry_translation_sigma_m: 0.1
  odometry_rotation_sigma_deg: 0.05
  heading_drift_min_span_s: 30.0
  heading_drift_from_closures: true
  untied_intra_sigma_m: 0.5
  max_iterations: 50
  online_relative_error_tol: 1.0e-05
output:
  map_resolution_m: null
