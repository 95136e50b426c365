# More crowded (Table II): 10-14 dynamic humans plus 0-2 static, 8-12 obstacles
# (reference: test_more_human.py). Everything else as in `train`.
name: more_crowded
humans: {count_min: 10, count_max: 14, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
