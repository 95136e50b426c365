# More crowded: 10-14 humans, 8-12 obstacles (out of distribution).
# Table II of the HEIGHT paper; every field not set here keeps its default
# (heightnav.config, the paper's training distribution).
name: more_crowded
humans: {count_min: 10, count_max: 14, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
