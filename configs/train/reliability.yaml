# The learned reliability weight (hvio train reliability --config configs/train/reliability.yaml
# --out DIR): simulate -> run -> train rounds on all bench scenes; seeds >= 100 train, the dev
# seeds validate. See reliability_net/rounds.py and models/reliability/MODEL_CARD.md.
scenes: [tank_survey, pool_repetitive, harbor_turbid, agile_blur, blackout]
train_seeds: [100]
dev_seeds: [1]
duration_s: 6.0
scale: 1.0
rounds: 1     # the shipped model: one round (a second one did not fit the session; see MODEL_CARD.md)
workers: 2
sim_cache: runs/train/reliability_sim
model_version: "1.0.0"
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
