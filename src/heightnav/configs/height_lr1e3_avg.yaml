# A candidate faster recipe (issue 41): configs/height_lr1e3.yaml with the policy the
# moving average of the weights (decay 0.99 per update: ~the last 100 updates, 4e5 env
# steps). Training goes on from the last weights, so with the same seed the optimizer's
# trajectory is height_lr1e3's: the two runs differ only in which weights are evaluated.
scenario: train
policy: height
policy_kwargs:
  human_embed_size: 64
  hh_heads: 4
  attention_out_proj: false
  head_sizes: [128, 128]
seed: 0
total_steps: 12000000
num_envs: 256
rollout_steps: 16
# speed settings, chosen on the machine at hand (see the README's speed section): the
# update under bf16 where a timed step says it is faster (AMX CPUs, GPUs), one trainer
# process per core (data-parallel), the GPU when there is one. "auto" settles by timing
# (kept on --resume): for bit-identical reruns pin them (e.g. bf16: off, workers: 2).
# The shipped model (models/height/) was trained with this file and --set seed=1 (seed 0:
# models/height/seed0/): 2 workers, fp32 as auto chose.
bf16: auto
workers: 0
device: auto
ppo:
  learning_rate: 0.001
  anneal_lr: true
  epochs: 2
  num_minibatches: 4
  gamma: 0.99
  gae_lambda: 0.95
  clip_coef: 0.2
  clip_value: true
  value_coef: 0.5
  entropy_coef: 0.01
  max_grad_norm: 0.5
  normalize_advantages: true
  normalize_rewards: true
  bootstrap_truncated: true
weight_average: 0.99
checkpoint_every: 50
keep_checkpoints: 5
eval_every: 250
eval_episodes: 100
stats_window: 500
