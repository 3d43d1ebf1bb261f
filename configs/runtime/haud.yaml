# HAUD (ZED2 stereo 672x376 @ 30 Hz, IMU 400 Hz, mocap ground truth). IMU noise: nominal ZED2 values.
base: default.yaml
name: haud
imu:
  gyro_noise_density: 7.0e-4
  accel_noise_density: 1.4e-3
  gyro_random_walk: 2.0e-5
  accel_random_walk: 8.0e-4
estimator:
  use_depth: false
