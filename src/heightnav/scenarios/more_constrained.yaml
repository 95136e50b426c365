# More constrained (Table II): 5-9 dynamic humans plus 0-2 static, 13-17 obstacles with
# a 0.5 m minimum gap (reference: test_more_obs.py:58-60). Everything else as in `train`.
name: more_constrained
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 13, count_max: 17, min_gap: 0.5}
