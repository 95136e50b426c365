# Issue 42: which of our DS-RNN mends makes the difference? The authors' form
# (configs/table2_faithful_dsrnn.yaml) with one of our mends put back at a time, seed 0:
# masked padding, scores / sqrt(d), padded slots' states zeroed.
#   heightnav sweep configs/table2_faithful_dsrnn_mends.yaml --out runs/faithful_dsrnn_mends --max-parallel 1
base: height_2026-12.yaml
grid:
  seed: [0]
  policy: [dsrnn]
  set:
    total_steps: [20000000]
    policy_kwargs:
      - {temperature: edges, carry_padding: true}   # + our masking
      - {pad_fill: 15.0, carry_padding: true}       # + our 1 / sqrt(d)
      - {pad_fill: 15.0, temperature: edges}        # + our zeroed padding states
eval:
  scenarios: all
  episodes: 500
retries: 2
