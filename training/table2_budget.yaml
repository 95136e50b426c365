# Issue 42's training-budget study: HEIGHT, HomoGAT and DS-RNN (the Table II sweep's seed 0
# of each, trained 2e7 env steps with the 2026-12 recipe) trained on to 1e8 env steps.
#
# The packed Table II trials keep weights only (no optimizer state, no reward normalizer),
# so each trial starts from its 2e7 weights (`init`, `train --init`) with a fresh Adam and
# return normalizer, and the learning rate of a 1e8-step schedule from 2e7 on: 0.8 x 3e-4 =
# 2.4e-4 at the start, annealed to 0 over the 8e7 steps. Its env steps count from the init:
# add 2e7 for the study's budget. `keep_every: 7300` keeps the checkpoint of update 7300
# (2.99e7 + 2e7 = 4.99e7 steps: the 5e7 test point) and of update 14600 (7.98e7 steps) past
# the usual last five.
#
#   heightnav sweep training/table2_budget.yaml --out runs/table2_budget --max-parallel 1
#   heightnav eval --policy runs/table2_budget/<trial>/checkpoints/update_0007300.pt \
#       --scenario all --episodes 500 --json runs/table2_budget/<trial>/eval_5e7.json
base: ../configs/height_2026-12.yaml
grid:
  seed: [0]
  policy: [height, homogat, dsrnn]
  set:
    total_steps: [80000000]
    policy_kwargs: [{}]
    ppo.learning_rate: [0.00024]
    keep_every: [7300]
init:
  height: table2_sweep/height-seed0/checkpoints/latest.pt
  homogat: table2_sweep/homogat-seed0/checkpoints/latest.pt
  dsrnn: table2_sweep/dsrnn-seed0/checkpoints/latest.pt
eval:
  scenarios: all
  episodes: 500
retries: 2
