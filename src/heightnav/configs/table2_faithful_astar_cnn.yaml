# Issue 42's faithful A*+CNN row: A*+CNN with the authors' waypoint reward (+1 for each of
# its 6 A* waypoints reached within two robot radii, once per waypoint; their
# calc_reward, which the paper text calls a heading-direction reward), two seeds, with the
# recipe of the Table II rows (configs/table2_sweep.yaml), beside our A*+CNN.
#   heightnav sweep configs/table2_faithful_astar_cnn.yaml --out runs/faithful_astar_cnn --max-parallel 1
base: height_2026-12.yaml
grid:
  seed: [0, 1]
  policy: [astar_cnn]
  set:
    total_steps: [20000000]
    policy_kwargs: [{}]
    scenario_overrides: [[reward.waypoint_reward=1]]
eval:
  scenarios: all
  episodes: 500
retries: 2
