# Issue 42's faithful HEIGHT row: HEIGHT as the authors have it (fidelity row 15: a Linear
# before each of the HH attention's q/k/v projections, the RH attention pooling the human
# features themselves, RH scores x the number of human slots / sqrt(d), a second Linear
# after the point-cloud CNN; 478,746 parameters at the paper's sizes), two seeds, with
# the recipe of the Table II rows (configs/table2_sweep.yaml), shown beside our HEIGHT,
# never replacing it. Its ablation in the same form: table2_faithful_no_attn.yaml.
#   heightnav sweep configs/table2_faithful_height.yaml --out runs/faithful_height --max-parallel 1
# Cost: as our paper-size HEIGHT, ~1.5-2 h per trial on both cores of the 2-core dev machine.
base: height_2026-12.yaml
grid:
  seed: [0, 1]
  policy: [height]
  set:
    total_steps: [20000000]
    policy_kwargs: [{hh_pre_proj: true, rh_value_proj: false, rh_temperature: edges,
                     obstacle_linears: 2}]
eval:
  scenarios: all
  episodes: 500
retries: 2
