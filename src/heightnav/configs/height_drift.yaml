# The drift-robust HEIGHT (issue 44, models/height_drift/): the shipped `height` fine-tuned
# (heightnav train --config height_drift --init src/heightnav/models/height.npz) with the
# fused point cloud (the map's rays, the LiDAR's where it sees something closer) in worlds
# whose map is out of date: no drift (validation), 30% and 50% of the obstacles moved
# 0.5 m, and one unmapped obstacle on the start-goal line. The LiDAR is imperfect (2 cm
# range noise, 1% dropouts). Everything else: configs/height.yaml.
scenario: train
scenario_overrides: [sensors.point_cloud_source=fused, sensors.lidar_range_noise_std=0.02,
                     sensors.lidar_dropout=0.01]
mix:
  drift: 0.25
  drift_heavy: {scenario: drift, share: 0.25, overrides: [drift.moved_fraction=0.5]}
  unmapped_on_path: {scenario: train, share: 0.25,
                     overrides: [drift.unmapped_count=1, drift.unmapped_placement=path]}
mix_overrides: [sensors.point_cloud_source=fused, sensors.lidar_range_noise_std=0.02,
                sensors.lidar_dropout=0.01]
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
# speed settings, chosen on the machine at hand (see the README's speed section): the
# update under bf16 where a timed step says it is faster (AMX CPUs, GPUs), one trainer
# process per core (data-parallel), the GPU when there is one. "auto" settles by timing
# (kept on --resume): for bit-identical reruns pin them (e.g. bf16: off, workers: 2).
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
