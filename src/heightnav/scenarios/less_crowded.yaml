# Less crowded: 0-4 humans, 8-12 obstacles (out of distribution).
# Table II of the HEIGHT paper; every field not set here keeps its default
# (heightnav.config, the paper's training distribution).
name: less_crowded
humans: {count_min: 0, count_max: 4, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
