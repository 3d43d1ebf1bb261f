# The learned reliability weight (hvio train reliability --config configs/train/reliability.yaml
# --out DIR): simulate -> run -> train rounds on all bench scenes; seeds >= 100 train, the dev
# seeds validate. See reliability_net/rounds.py and models/reliability/MODEL_CARD.md.
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100]
dev_seeds: [1]
duration_s: 20.0   # the bench's length: blackout's dark window (9-11 s) and long tracks are in the data
scale: 1.0
rounds: 2          # round 1 collects with the hand-made weight, round 2 with round 1's model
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
