# Training world of the robust HEIGHT (models/height_robust/, issue 18): the `train` world
# (5-9 dynamic + 0-2 static humans, 8-12 obstacles, TurtleBot 2 wheels) with a mix of human
# models and speeds: each dynamic human walks by ORCA or by the social force model (one
# chance in two, drawn at reset) at a preferred speed from 0.4 m/s (the paper's crowd) to
# 1.5 m/s (a brisk walker in the ETH/UCY recordings).
name: mixed_crowd
humans:
  count_min: 5
  count_max: 9
  static_min: 0
  static_max: 2
  social_force_fraction: 0.5
  pref_speed_min: 0.4
  pref_speed_max: 1.5
obstacles: {count_min: 8, count_max: 12}
