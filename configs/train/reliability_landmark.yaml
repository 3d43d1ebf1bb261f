# Candidate 3.0.0 (docs/reliability.md "The landmark truth"): one collection round with the
# hand-made weight on training seeds 100-101, the true error measured against the track's
# landmark (the mean of its seabed points within 20 frames either side, the smoother's 2-s span
# at 20 Hz) instead of one earlier ray, harbor_turbid's observations 4 times in the replay.
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100, 101]
dev_seeds: [1]
dev_scenes: [harbor_turbid, blackout]
duration_s: 20.0
truth_kind: landmark
truth_window_frames: 20
scene_repeats: {harbor_turbid: 4}
scale: 1.0
rounds: 1
workers: 2
sim_cache: runs/sim
model_version: "3.0.0"
train:
  hidden: 32
  w_min: 0.05
  sigma_ref_px: 1.0        # replaced by the hand-made scale (scale_to_handmade)
  nu: 4.0
  epochs: 30
  batch_size: 4096
  lr: 0.003
  weight_decay: 0.0001
  seed: 0
  priority_alpha: 0.5
  replay_capacity: 4000000
  scale_to_handmade: true
