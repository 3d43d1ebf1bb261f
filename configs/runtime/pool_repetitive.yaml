# Simulated HAUD-like pool (configs/bench/pool_repetitive.yaml): stereo 672x376 @ 30 Hz, IMU 400 Hz, repeated tiles.
# Only what differs from default.yaml; docs/configuration.md has the measurements behind the values.
base: default.yaml
name: pool_repetitive
imu:
  gyro_noise_density: 1.4e-4
  accel_noise_density: 1.6e-3
  gyro_random_walk: 1.5e-5
  accel_random_walk: 2.5e-3
frontend:
  stereo:
    tracked_forward_only: true  # tracks that kept a stereo depth skip the backward check
