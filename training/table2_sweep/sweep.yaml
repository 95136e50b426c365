base: base.yaml
grid:
  seed:
  - 0
  - 1
  - 2
  policy:
  - height
  - homogat
  - astar_cnn
  - drl_vo
  - height_no_attn
  - height_rh
  - height_hh
  - dsrnn
  set:
    total_steps:
    - 20000000
    policy_kwargs:
    - {}
eval:
  scenarios: all
  episodes: 500
retries: 2
