# Training distribution: 5-9 humans (0-2 static), 8-12 obstacles.
# Table II of the HEIGHT paper; every field not set here keeps its default
# (heightnav.config, the paper's training distribution).
name: train
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
robot: {min_crossed_obstacles: 0}
