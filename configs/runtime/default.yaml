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
inference:
  onnx_library: ""            # empty: $HVIO_ORT_LIBRARY, else the onnxruntime wheel's library
  intra_op_threads: 1
