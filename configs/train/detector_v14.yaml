# Fourth continuation (model 1.4.0): resumes detector_v13.yaml's epoch-54 checkpoint (copied into out_dir) at 320x256 for 16 more epochs (warm restart of the cosine at 77 % of its course)
data:
  root: ../../../shared/data/uodd   # relative to this file: ../shared/data/uodd beside the repo
  cache_dir: ~/.cache/hybrid_vio/uodd_cache
out_dir: runs/train/detector_v14
model:
  input_width: 320
  input_height: 256
  widths: [16, 32, 64, 96, 128]
  depths: [1, 1, 2, 1]
  fpn_channels: 64
  level_ranges: [0.0, 32.0, 64.0, 100000.0]
  center_radius: 1.5
augment:
  hflip: 0.5
  vflip: 0.0
  scale_min: 0.7
  scale_max: 1.3
  colour_cast: 0.8
  haze: 0.4
  haze_max: 0.4
  blur: 0.2
  noise: 0.2
  noise_std: 0.03
  mosaic: 0.0
optim:
  epochs: 70
  batch_size: 16
  lr: 0.002
  weight_decay: 0.05
  warmup_iters: 150
  min_lr_ratio: 0.05
  ema_decay: 0.998
  grad_clip: 10.0
class_names: [sea_cucumber, sea_urchin, scallop]
seed: 0
threads: 1
eval_every: 2
max_minutes: 0.0
model_version: "1.4.0"
