# Less constrained (Table II): 5-9 dynamic humans plus 0-2 static, 3-7 obstacles
# (reference: test_less_obs.py). Everything else as in `train`.
name: less_constrained
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 3, count_max: 7}
