# Table II of the paper as one sweep: every learned method, three seeds, on the faithful
# `train` scenario with configs/height.yaml's PPO settings, then 500 test episodes per
# setting and the report. Run it with
#   heightnav sweep configs/table2_sweep.yaml --out runs/table2 --max-parallel 1
# and again after any interruption (finished trials are skipped, the others resume);
# `heightnav sweep runs/table2 --status` shows where it stands. 8 methods x 3 seeds x 2e7
# steps is ~24 x 0.6 h on a 2-core machine at ~10k env-steps/s.
base: height.yaml
grid:
  policy: [height, homogat, dsrnn, astar_cnn, drl_vo, height_no_attn, height_rh, height_hh]
  seed: [0, 1, 2]
  set:
    total_steps: [20000000]
    # height.yaml's network sizes are HEIGHT's keywords: every method here uses its own
    # defaults (the paper's sizes)
    policy_kwargs: [{}]
eval:
  scenarios: all
  episodes: 500
retries: 2
