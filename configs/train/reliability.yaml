# The shipped learned weight, model 3.0.0 (hvio train reliability --config configs/train/reliability.yaml
# --out DIR; models/reliability/MODEL_CARD.md): one collection round with the hand-made weight on
# all bench scenes, training seeds 100-101 (>= 100: never evaluated), dev seed 1; the error against
# the track's first ray. The runtime mixes it with the hand-made weight (estimator.learned_share).
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100, 101]
dev_seeds: [1]
dev_scenes: [harbor_turbid, blackout]
duration_s: 20.0   # the bench's length: blackout's dark window (9-11 s) and long tracks are in the data
truth_kind: ray
truth_window_frames: 0
scene_repeats: {harbor_turbid: 4}   # mono harbor_turbid is otherwise 8 % of every minibatch
scale: 1.0
rounds: 1          # round 2 (collect with round 1's model) was not run for this model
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
