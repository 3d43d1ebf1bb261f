# Runtime options (hvio-run / hvio run). Every key is required; unknown keys are errors.
# Loaded by both runtime_cpp (RuntimeOptions) and hybrid_vio.config (RuntimeConfig).
name: default
imu:                          # Kalibr / EuRoC units (docs/conventions.md)
  gyro_noise_density: 1.6968e-4   # rad/s/sqrt(Hz)
  accel_noise_density: 2.0e-3     # m/s^2/sqrt(Hz)
  gyro_random_walk: 1.9393e-5     # rad/s^2/sqrt(Hz)
  accel_random_walk: 3.0e-3       # m/s^3/sqrt(Hz)
  integration_sigma: 1.0e-8       # m/s^2
  gravity_mps2: 9.81
smoother:
  lag_s: 2.0                  # fixed-lag window (method.md M5)
estimator:                    # method.md section 1 (runtime_cpp/include/hvio/backend/estimator_options.h)
  keyframe_interval_s: 0.25   # a keyframe at least this often (also through visual gaps)
  relinearize_skip: 1
  pixel_sigma_px: 1.0         # visual noise: Robust(Huber(huber_k), Isotropic(sigma / sqrt(w)))
  use_huber: true
  huber_k: 1.345
  weight_mode: handmade       # uniform | handmade | learned
  min_weight: 0.05
  min_track_observations: 2
  min_depth_m: 0.2
  max_depth_m: 25.0
  max_reprojection_px: 8.0
  min_features: 12            # fewer tracked features: a visual gap, IMU only
  init_velocity_sigma_mps: 0.3
  init_accel_bias_sigma: 0.05
  init_gyro_bias_sigma: 0.01
  init_imu_window_s: 0.5
  use_depth: true             # pressure/depth factor where the sequence has pressure
  depth_sigma_m: 0.02
  max_speed_mps: 4.0          # faster: divergence, re-initialise
  max_imu_gap_s: 0.5
inference:
  onnx_library: ""            # empty: $HVIO_ORT_LIBRARY, else the onnxruntime wheel's library
  intra_op_threads: 1
