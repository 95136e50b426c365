name: hallway
world:
  arena_size: 12.0
  time_step: 0.1
  max_steps: 491
humans:
  count_min: 1
  count_max: 3
  static_min: 0
  static_max: 1
  static_added: false
  radius: 0.3
  pref_speed_min: 0.4
  pref_speed_max: 0.6
  reactive_fraction: 1.0
  circle_radius: 4.0
  circle_noise: 2.0
  mirror_goal: true
  static_on_circle: true
  start_clearance: 3.0
  static_start_clearance: 1.5
  new_goal: circle
  goal_tolerance: 0.3
  stuck_window: 20
  stuck_check_interval: 10
  stuck_speed: 0.1
  safety_margin: 0.1
  neighbor_dist: 10.0
  max_neighbors: 10
  time_horizon: 5.0
  time_horizon_obst: 5.0
  max_placement_tries: 100
  robot_radius_scale: 1.0
  freeze_unseen_within: 0.0
  social_force_fraction: 0.0
  social_force:
    relaxation_time: 0.5
    agent_strength: 7.0
    agent_range: 0.3
    anisotropy: 0.5
    obstacle_strength: 50.0
    obstacle_range: 0.2
  replay:
    scenes: []
    files: {}
    window:
    - 0.0
    - 1.0
    playback_rate: 1.0
    robot_path: across
    path_offset: 2.0
    start_clearance: 0.3
    start_free_time: 1.0
    keep_fraction: 1.0
obstacles:
  count_min: 0
  count_max: 0
  size_mean: 1.0
  size_std: 0.6
  size_min: 0.1
  size_max: 5.0
  min_gap: 1.0
  placement: corner
  corner_range:
  - -5.5
  - 3.5
  rotate: false
  max_placement_tries: 50
robot:
  radius: 0.2
  max_speed: 0.5
  max_rotation: 1.0
  delta_speed: 0.05
  delta_rotation: 0.1
  goal_dist_min: 5.0
  goal_dist_max: 12.0
  start_goal_box: 0.0
  min_crossed_obstacles: 0
  max_placement_tries: 200
  kinematics: diff_drive
  wheel_radius: 0.035
  wheel_speed_max: 11.5
  wheel_noise_std: 0.15
  start_delay_steps: 2
  track_width: 0.23
  wheelbase: 0.42
  max_steering: 0.6
  command_delay_steps: 1
  observation_delay_steps: 0
sensors:
  num_rays: 180
  ray_range: 25.0
  detection_fov: 360.0
  detection_range_min: 0.0
  detection_range_max: 15.0
  occlusion: true
  detection_center_ray: false
  max_humans: 9
  position_noise_std: 0.0
  velocity_noise_std: 0.0
  lidar_with_humans: false
  obstacle_circles: false
  obstacle_circle_spacing: 0.4
  max_obstacle_circles: 0
  obstacle_edges: false
  occupancy_grid: false
  grid_size: 32
  grid_resolution: 0.25
reward:
  variant: paper
  reverse_scale: 0.1
  goal_reward: 20.0
  collision_penalty: -20.0
  goal_radius: 0.3
  discomfort_dist: 0.25
  potential_scale: 4.0
  spin_scale: 0.05
  spin_in_place_penalty: 0.0
  time_penalty: 0.025
map:
  file: hallway
  min_blob_cells: 0
  robot_start_regions:
  - - 0.6
    - 5.6
    - 2.2
    - 7.0
  - - 0.6
    - 0.6
    - 2.4
    - 4.4
  robot_goal_regions:
  - - 9.8
    - 5.6
    - 11.4
    - 7.0
  - - 9.6
    - 1.4
    - 11.4
    - 4.4
  human_regions:
  - - 0.6
    - 5.6
    - 2.0
    - 7.0
  - - 10.0
    - 5.6
    - 11.4
    - 7.0
  - - 5.4
    - 5.6
    - 6.6
    - 7.0
  - - 4.8
    - 2.6
    - 7.2
    - 4.4
  - - 0.6
    - 0.6
    - 2.2
    - 2.0
  - - 9.8
    - 1.4
    - 11.4
    - 3.0
robot_model: ''
