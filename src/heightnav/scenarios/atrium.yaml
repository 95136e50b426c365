# Map-based: the Jackal in a crowded atrium (maps/atrium, 16 m x 14 m: four entrances,
# pillars, benches, a planter), after the paper's real-world set-up (its appendix):
# 14-25 people walking between the entrances and the hall's corners, start-goal 6-11 m,
# the Clearpath Jackal with a ZED 2i camera (robot_model: jackal: command queue,
# acceleration limit, spin-in-place penalty, 110 degree camera field of view, unseen
# people near the robot stop, reactive people give it twice its radius). Everyone reacts
# to the robot, as people in a real building do. Regions are boxes
# [x_min, y_min, x_max, y_max] in the map frame (m).
name: atrium
robot_model: jackal
map:
  file: atrium
  robot_start_regions:
    - [1.2, 1.2, 5.6, 12.8]    # left third of the hall
    - [10.4, 1.2, 14.8, 12.8]  # right third
  robot_goal_regions:
    - [1.2, 1.2, 5.6, 12.8]
    - [10.4, 1.2, 14.8, 12.8]
  human_regions:
    - [0.3, 5.9, 2.0, 8.1]     # left entrance
    - [14.0, 5.9, 15.7, 8.1]   # right entrance
    - [6.9, 0.3, 9.1, 2.4]     # bottom entrance
    - [6.9, 11.6, 9.1, 13.7]   # top entrance
    - [0.4, 0.4, 3.0, 3.0]     # the corners
    - [13.0, 0.4, 15.6, 3.0]
    - [0.4, 11.0, 3.0, 13.6]
    - [13.0, 11.0, 15.6, 13.6]
humans: {count_min: 14, count_max: 25, static_min: 0, static_max: 2,
         reactive_fraction: 1.0, static_added: false}
obstacles: {count_min: 0, count_max: 0}
robot: {start_goal_box: 0.0, goal_dist_min: 6.0, goal_dist_max: 11.0, min_crossed_obstacles: 0}
# the camera: people within 10 m (the ZED 2i's body tracking is reliable to about that)
sensors: {detection_range_min: 0.0, detection_range_max: 10.0}
