# Map-based: a 2.2 m corridor above a room, joined by one 1.2 m doorway (maps/hallway).
# The robot drives corridor <-> room or along the corridor; humans walk between the
# corridor ends and the room. As in the paper's real hallway (Sec. VI and appendix): a low
# density crowd (1-3 people here, 1-2 there) and detections from a 360 deg lidar
# (TurtleBot 2i + RPLIDAR + DR-SPAAM), 15 m range. Everyone is reactive (sees the robot),
# as people in a real building do; the training arena keeps the paper's 20%. For the
# paper's Jackal camera instead: --set sensors.detection_fov=120 sensors.detection_range_min=1
# Regions are boxes [x_min, y_min, x_max, y_max] in the map frame (metres).
name: hallway
map:
  file: hallway
  robot_start_regions:
    - [0.6, 5.6, 2.2, 7.0]    # corridor, left end
    - [0.6, 0.6, 2.4, 4.4]    # room, left
  robot_goal_regions:
    - [9.8, 5.6, 11.4, 7.0]   # corridor, right end
    - [9.6, 1.4, 11.4, 4.4]   # room, right
  human_regions:
    - [0.6, 5.6, 2.0, 7.0]    # corridor, left end
    - [10.0, 5.6, 11.4, 7.0]  # corridor, right end
    - [5.4, 5.6, 6.6, 7.0]    # corridor, at the doorway
    - [4.8, 2.6, 7.2, 4.4]    # room, below the doorway
    - [0.6, 0.6, 2.2, 2.0]    # room, lower left
    - [9.8, 1.4, 11.4, 3.0]   # room, lower right
humans: {count_min: 1, count_max: 3, static_min: 0, static_max: 1,
         reactive_fraction: 1.0,
         static_added: false}
obstacles: {count_min: 0, count_max: 0}
robot: {start_goal_box: 0.0, goal_dist_min: 5.0, goal_dist_max: 12.0, min_crossed_obstacles: 0}
sensors: {detection_fov: 360.0, detection_range_min: 0.0, detection_range_max: 15.0,
          max_humans: 9}
