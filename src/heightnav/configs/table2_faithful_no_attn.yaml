# Issue 42: the authors' "No attn" beside their HEIGHT (table2_faithful_height.yaml): every
# human slot summed, the padded ones holding their dummy person (sum_padding), and their
# second Linear after the point-cloud CNN; two seeds, the Table II rows' recipe. So
# "their HEIGHT vs their ablation" is measured as "our HEIGHT vs our ablation" is.
#   heightnav sweep configs/table2_faithful_no_attn.yaml --out runs/faithful_no_attn --max-parallel 1
base: height_2026-12.yaml
grid:
  seed: [0, 1]
  policy: [height_no_attn]
  set:
    total_steps: [20000000]
    policy_kwargs: [{sum_padding: true, obstacle_linears: 2}]
eval:
  scenarios: all
  episodes: 500
retries: 2
