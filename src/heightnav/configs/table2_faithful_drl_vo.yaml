# Issue 42's faithful DRL-VO row: DRL-VO as Xie and Dames define it, beside our DRL-VO:
# a forward-only robot (v in [0, max_speed]; ours reverses on ~74% of its steps), the
# pedestrian map with velocity channels (occupancy, forward and left velocity per cell)
# and their heading reward (0.6 * (pi/6 - |d|), d the velocity-obstacle-free direction
# nearest the sub-goal; heightnav.policies.vo_heading), with the recipe of the Table II
# rows (configs/table2_sweep.yaml), two seeds. The trained network keeps the forward-only
# robot and the velocity channels wherever it is evaluated (policies.spec.kept_settings).
#   heightnav sweep configs/table2_faithful_drl_vo.yaml --out runs/faithful_drl_vo --max-parallel 1
base: height_2026-12.yaml
grid:
  seed: [0, 1]
  policy: [drl_vo]
  set:
    total_steps: [20000000]
    policy_kwargs: [{}]
    scenario_overrides: [[robot.reverse=false, sensors.grid_velocity=true,
                          reward.vo_heading_reward=0.6]]
eval:
  scenarios: all
  episodes: 500
retries: 2
