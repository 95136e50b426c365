# A candidate faster recipe (issue 41): configs/height_anneal12.yaml (the current recipe
# with the learning rate annealed over 1.2e7 env steps) with a 3.3x higher starting
# learning rate, 1e-3, nothing else changed. The current recipe takes only 8 Adam steps
# per 4,096 samples (~39k steps to 0.85); this tests whether its learning is limited by
# the step size. Against height_anneal12 it isolates the rate.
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
checkpoint_every: 50
keep_checkpoints: 5
eval_every: 250
eval_episodes: 100
stats_window: 500
