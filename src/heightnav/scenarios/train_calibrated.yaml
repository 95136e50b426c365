# The train world with its simulated people calibrated on recorded pedestrians
# (issue 45, real2sim): orca fitted to eth, hotel, univ, zara1, zara2
# (1838 windows of 80 steps of 0.1 s).
# Fit: heightnav calibrate --out results/calibration --scenario-out src/heightnav/scenarios/train_calibrated.yaml
# Objective (mean ADE at the horizons, own speeds): default 0.722 m -> fitted 0.523 m.
# Fitted: pref_speed_min 0.302, pref_speed_max 1.7897, planning_radius 0.15, time_horizon 10, neighbor_dist 12.6922.
name: train_calibrated
humans:
  pref_speed_min: 0.302
  pref_speed_max: 1.79
  safety_margin: -0.15
  time_horizon: 10.0
  neighbor_dist: 12.692
  social_force_fraction: 0.0
