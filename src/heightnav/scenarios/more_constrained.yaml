# More constrained: 5-9 humans, 13-17 obstacles (out of distribution).
# Table II of the HEIGHT paper; every field not set here keeps its default
# (heightnav.config, the paper's training distribution).
name: more_constrained
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 13, count_max: 17}
