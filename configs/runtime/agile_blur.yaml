# Simulated agile run (configs/bench/agile_blur.yaml): fast yaw and heave, motion blur.
# Only what differs from default.yaml; docs/configuration.md has the measurements behind the values.
base: default.yaml
name: agile_blur
imu:
  gyro_noise_density: 1.7e-4
  gyro_random_walk: 1.9e-5
frontend:
  klt:
    imu_rotation_prior: true    # fast yaw: the gyro rotation since the previous frame seeds KLT
  stereo:
    tracked_forward_only: true  # tracks that kept a stereo depth skip the backward check
  ransac:
    use_rotation_prior: true    # 2-point RANSAC: under blur the 5-point one ran to its cap
estimator:
  keyframe_interval_s: 0.2
  min_keyframe_interval_s: 0.13  # with relinearize_threshold 0.03: the speed / accuracy trade in docs
  relinearize_threshold: 0.03
  init_velocity_sigma_mps: 0.5
