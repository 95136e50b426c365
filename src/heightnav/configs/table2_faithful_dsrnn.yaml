# Issue 42's faithful DS-RNN row: DS-RNN as the authors have it (their padded slots filled
# with 15 and attended to, attention scores x num_edges / sqrt(d), padded slots' edge
# states carried; policies.baselines.DSRNN's switches), two seeds, with the recipe of the
# Table II rows (configs/table2_sweep.yaml), shown beside our DS-RNN, never replacing it.
#   heightnav sweep configs/table2_faithful_dsrnn.yaml --out runs/faithful_dsrnn --max-parallel 1
# Cost: as our DS-RNN, ~3-4 h per trial on both cores of the 2-core dev machine.
base: height_2026-12.yaml
grid:
  seed: [0, 1]
  policy: [dsrnn]
  set:
    total_steps: [20000000]
    policy_kwargs: [{pad_fill: 15.0, temperature: edges, carry_padding: true}]
eval:
  scenarios: all
  episodes: 500
retries: 2
