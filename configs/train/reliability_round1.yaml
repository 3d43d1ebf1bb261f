# The 2.0.0 candidate's first round as measured in session 9 (docs/reliability.md): the shipped
# recipe (reliability.yaml) with one round and dev runs on the two scenes of the acceptance.
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100]
dev_seeds: [1]
duration_s: 20.0   # the bench's length: blackout's dark window (9-11 s) and long tracks are in the data
scale: 1.0
rounds: 1
workers: 1         # one run at a time: the machine is shared
sim_cache: runs/sim
model_version: "2.0.0"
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
dev_scenes: [harbor_turbid, blackout]   # quick first pass: dev runs only where the acceptance is
