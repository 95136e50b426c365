# Test world of the generalization table (issue 18): `train` with ORCA humans walking
# 0.5-1.5 m/s, the range of the ETH/UCY recordings, instead of the paper's 0.4-0.6 m/s.
name: fast_crowd
humans:
  count_min: 5
  count_max: 9
  static_min: 0
  static_max: 2
  pref_speed_min: 0.5
  pref_speed_max: 1.5
obstacles: {count_min: 8, count_max: 12}
