# AQUALOC archaeological sequences: mono 968x608 radtan @ 20 Hz, IMU 200 Hz, pressure 60 Hz.
# IMU noise: nominal MEMS values; replace with the site's *_imu_noises.yaml.
base: default.yaml
name: aqualoc_archaeo
imu:
  gyro_noise_density: 5.0e-4
  accel_noise_density: 5.0e-3
  gyro_random_walk: 5.0e-5
  accel_random_walk: 5.0e-3
estimator:                    # mono: short tracks, scale held by weak landmark priors
  keyframe_interval_s: 0.2
  min_keyframe_interval_s: 0.02
  solver_iterations: 1
  factorization: qr           # with 10-m landmark priors Cholesky finds indeterminate systems
  min_track_observations: 3
  landmark_prior_sigma_m: 10.0
