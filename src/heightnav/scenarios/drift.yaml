# The `train` world with a map that is out of date (issue 44): each obstacle has moved
# 0.5 m (in a uniform direction) since the robot's map was made, with probability 0.3.
# Collisions and people use the true world; the map point cloud and the planners the map.
name: drift
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
drift: {moved_fraction: 0.3, move_distance: 0.5}
