# The reference implementation's PPO settings (shared/reference/NOTES.md), for comparison:
# 28 envs x 30 steps, 5 epochs, 2 minibatches of whole sequences, lr 5e-5, 2e8 steps,
# the reference network sizes, no reward normalization, time-outs treated as terminal.
scenario: train
policy: height
policy_kwargs:
  egocentric: false
seed: 0
total_steps: 200000000
num_envs: 28
rollout_steps: 30
bf16: false
ppo:
  learning_rate: 0.00005
  anneal_lr: true
  adam_eps: 0.00001
  epochs: 5
  num_minibatches: 2
  gamma: 0.99
  gae_lambda: 0.95
  clip_coef: 0.2
  clip_value: true
  value_coef: 0.5
  entropy_coef: 0.01
  max_grad_norm: 0.5
  normalize_advantages: true
  normalize_rewards: false
  bootstrap_truncated: false
checkpoint_every: 500
keep_checkpoints: 5
eval_every: 0
