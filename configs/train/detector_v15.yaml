# Model 1.5.0: fine-tunes the shipped 1.4.0 (its ONNX, init_from) on UODD train mixed with
# simulator renders of seeds >= 100 (python -m detection_training.renders, see MODEL_CARD.md);
# one command, resumable: hvio train detector --config configs/train/detector_v15.yaml [--resume]
data:
  root: ../../../shared/data/uodd   # relative to this file: ../shared/data/uodd beside the repo
  cache_dir: ~/.cache/hybrid_vio/uodd_cache
  extra_train: [../../runs/renders/train]
  extra_repeat: 1
out_dir: runs/train/detector_v15
init_from: ../../models/detector/uodd_detector.onnx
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
  epochs: 8
  batch_size: 16
  lr: 0.0004
  weight_decay: 0.05
  warmup_iters: 100
  min_lr_ratio: 0.05
  ema_decay: 0.998
  grad_clip: 10.0
class_names: [sea_cucumber, sea_urchin, scallop]
seed: 0
threads: 1
eval_every: 2
max_minutes: 55.0
model_version: "1.5.0"
