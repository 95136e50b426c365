# Test world of the generalization table (issue 18): `train` with every dynamic human
# walking by the social force model (Helbing-Molnar) at the paper's 0.4-0.6 m/s.
name: social_force_crowd
humans:
  count_min: 5
  count_max: 9
  static_min: 0
  static_max: 2
  social_force_fraction: 1.0
obstacles: {count_min: 8, count_max: 12}
