# The train world with its simulated people calibrated on recorded pedestrians
# (issue 45, real2sim): orca fitted to univ3
# (400 windows of 80 steps of 0.1 s).
# Fit: heightnav calibrate --scene univ3 --scene eth --scene hotel --scene univ --scene zara1 --scene zara2 --fit-on univ3 --out results/calibration/fit_on_univ3 --scenario-out src/heightnav/scenarios/train_calibrated_univ3.yaml
# Objective (mean ADE at the horizons, own speeds): default 1.222 m -> fitted 0.814 m.
# Fitted: pref_speed_min 0.2535, pref_speed_max 1.3219, planning_radius 0.15, time_horizon 8.5886, neighbor_dist 15.
name: train_calibrated_univ3
humans:
  pref_speed_min: 0.254
  pref_speed_max: 1.322
  safety_margin: -0.15
  time_horizon: 8.589
  neighbor_dist: 15.0
  social_force_fraction: 0.0
