# HEIGHT in a calibrated crowd (issue 45, models/height_calibrated/): the shipped `height`
# fine-tuned (heightnav train --config height_calibrated --init src/heightnav/models/height.npz)
# in the `train` world whose ORCA humans were fitted to the UCY students03 recording
# (scenario train_calibrated_univ3: 0.25-1.32 m/s, planning radius 0.15 m; heightnav
# calibrate --fit-on univ3), three envs in four, and in that recording replayed (its
# nearest 11 people: one observation shape) in the fourth. No test scene (eth, hotel,
# univ, zara1, zara2) shaped its training crowd, so one model is tested on all five
# replays. Everything else: configs/height.yaml, at the fine-tune rate of height_drift.
scenario: train_calibrated_univ3
scenario_overrides: []
mix:
  replay_univ3: 0.25
mix_overrides: [sensors.max_humans=11]
policy: height
policy_kwargs:
  human_embed_size: 64
  hh_heads: 4
  attention_out_proj: false
  head_sizes: [128, 128]
seed: 0
total_steps: 10000000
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
