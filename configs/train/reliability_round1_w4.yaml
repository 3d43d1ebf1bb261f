# 2.0.0 candidate round 1 with the truth over a window (docs/reliability.md): the round-1 config
# with truth_window_frames 4 (one keyframe interval, 0.2 s at 20 Hz) and harbor_turbid's
# observations four times in the replay buffer. Relabels the round-1 runs' features.csv.
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100]
dev_seeds: [1]
duration_s: 20.0
truth_window_frames: 4
scene_repeats: {harbor_turbid: 4}
scale: 1.0
rounds: 1
workers: 1
sim_cache: runs/sim
model_version: "2.0.0"
train:
  hidden: 32
  w_min: 0.05
  sigma_ref_px: 1.0
  nu: 4.0
  epochs: 30
  batch_size: 4096
  lr: 0.003
  weight_decay: 0.0001
  seed: 0
  priority_alpha: 0.5
  replay_capacity: 4000000
  scale_to_handmade: true
dev_scenes: [harbor_turbid, blackout]
