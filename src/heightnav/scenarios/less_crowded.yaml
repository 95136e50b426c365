# Less crowded (Table II): 0-4 dynamic humans plus 0-2 static, 8-12 obstacles
# (reference: test_less_human.py). Everything else as in `train`.
name: less_crowded
humans: {count_min: 0, count_max: 4, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
