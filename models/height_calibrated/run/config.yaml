scenario: train_calibrated_univ3
scenario_overrides: []
mix:
  replay_univ3: 0.25
mix_overrides:
- sensors.max_humans=11
policy: height
policy_kwargs:
  human_embed_size: 64
  hh_heads: 4
  attention_out_proj: false
  head_sizes:
  - 128
  - 128
seed: 0
total_steps: 10000000
num_envs: 256
rollout_steps: 16
ppo:
  learning_rate: 0.0001
  anneal_lr: true
  adam_eps: 1.0e-05
  gamma: 0.99
  gae_lambda: 0.95
  epochs: 2
  num_minibatches: 4
  clip_coef: 0.2
  clip_value: true
  value_coef: 0.5
  entropy_coef: 0.01
  max_grad_norm: 0.5
  normalize_advantages: true
  normalize_rewards: true
  target_kl: 0.0
  bootstrap_truncated: true
bf16: auto
device: auto
workers: 2
torch_threads: 0
checkpoint_every: 50
keep_checkpoints: 5
eval_every: 250
eval_episodes: 100
log_every: 1
stats_window: 500
