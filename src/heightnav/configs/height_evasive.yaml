# A candidate for issue 45 (real2sim, the 0.70 bar on the recorded scenes): the robust
# HEIGHT fine-tuned where nobody makes way for the robot. Most of its failures on the
# replays are people walking into it (hit, not at fault: results/calibration/
# height_calibrated/README.md), and the replayed people never react; its training crowds
# react to the robot one time in five. Here the calibrated crowd (fitted on UCY univ3,
# which is none of the five test scenes) is non-reactive, beside the robust model's own
# recorded world (univ3 thinned to half, 1.5x faster, a quarter of the envs).
#   heightnav train --config height_evasive --init src/heightnav/models/height_robust.npz --out runs/height_evasive
scenario: train_calibrated_univ3
scenario_overrides: [humans.reactive_fraction=0.0]
mix:
  replay_univ3: 0.25
mix_overrides: [sensors.max_humans=11, humans.replay.keep_fraction=0.5,
                humans.replay.playback_rate=1.5]
policy: height
policy_kwargs:
  human_embed_size: 64
  hh_heads: 4
  attention_out_proj: false
  head_sizes: [128, 128]
seed: 0
total_steps: 6000000
num_envs: 256
rollout_steps: 16
bf16: auto
workers: 0
device: auto
ppo:
  learning_rate: 0.0001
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
