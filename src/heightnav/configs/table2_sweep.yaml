# Table II of the paper as one sweep: every learned method, three seeds, on the faithful
# `train` scenario with the PPO settings of the 2026-12 recipe (configs/height_2026-12.yaml,
# height.yaml as it was when the table was trained), then 500 test episodes per
# setting and the report. Run it with
#   heightnav sweep configs/table2_sweep.yaml --out runs/table2 --max-parallel 2
# and again after any interruption (finished trials are skipped, the others resume);
# `heightnav sweep runs/table2 --status` shows where it stands. `seed` is listed first, so
# seed 0 of every method trains before any second seed: a one-seed Table II is complete
# after 8 trials. Cost on the 2-core dev machine: the paper-size HEIGHT ran 5.2e6 steps in
# 1,730 s with other jobs beside it (~3,000 env-steps/s; ~5,000 at the end, alone), so
# 1.1-1.9 h per 2e7-step trial and ~27-45 h for the 24.
base: height_2026-12.yaml  # the recipe every row was trained with
grid:
  seed: [0, 1, 2]
  # DS-RNN last: it trains ~3x slower than HEIGHT here (~4.5 h on one core; its
  # encoder runs an MLP over ~110-160 obstacle circles per step)
  policy: [height, homogat, astar_cnn, drl_vo, height_no_attn, height_rh, height_hh, dsrnn]
  set:
    total_steps: [20000000]
    # height.yaml's network sizes are HEIGHT's keywords: every method here uses its own
    # defaults (the authors' sizes where their code has the network; each class's
    # docstring says where it differs)
    policy_kwargs: [{}]
eval:
  scenarios: all
  episodes: 500
retries: 2
