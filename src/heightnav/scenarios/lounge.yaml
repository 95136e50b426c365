# Map-based: a 12 m x 10 m lounge with furniture (maps/lounge): two seating groups, a bar
# counter, a bookshelf, a pillar and plants. As in the paper's real lounge: more people
# than the hallway and detections from a 360 deg lidar (TurtleBot 2i + RPLIDAR +
# DR-SPAAM), 15 m range. Everyone is reactive (sees the robot), as people in a real
# building do. Regions are boxes [x_min, y_min, x_max, y_max] in the map frame (m).
name: lounge
map:
  file: lounge
  robot_start_regions:
    - [0.8, 0.6, 4.8, 2.2]    # bottom left
    - [4.8, 2.0, 6.8, 4.8]    # centre
    - [10.0, 0.6, 11.4, 3.0]  # bottom right
  robot_goal_regions:
    - [1.0, 6.0, 4.6, 8.2]    # top left
    - [9.8, 5.8, 11.4, 8.0]   # right
    - [4.8, 7.2, 6.6, 9.4]    # top centre
  human_regions:
    - [0.8, 0.6, 4.8, 2.2]
    - [1.0, 6.0, 4.6, 8.2]
    - [4.8, 2.0, 6.8, 4.8]
    - [7.2, 7.7, 11.0, 8.3]   # along the bar counter
    - [10.0, 0.6, 11.4, 3.0]
    - [9.8, 5.8, 11.4, 8.0]
humans: {count_min: 3, count_max: 6, static_min: 0, static_max: 2,
         reactive_fraction: 1.0,
         static_added: false}
obstacles: {count_min: 0, count_max: 0}
robot: {start_goal_box: 0.0, goal_dist_min: 5.0, goal_dist_max: 11.0, min_crossed_obstacles: 0}
sensors: {detection_fov: 360.0, detection_range_min: 0.0, detection_range_max: 15.0,
          max_humans: 9}
