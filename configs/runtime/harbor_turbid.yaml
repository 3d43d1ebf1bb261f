# Simulated AQUALOC-like harbour (configs/bench/harbor_turbid.yaml): mono fisheye 640x512 @ 20 Hz, IMU 200 Hz, pressure.
# Only what differs from default.yaml; docs/configuration.md has the measurements behind the values.
base: default.yaml
name: harbor_turbid
imu:
  gyro_noise_density: 2.4e-4
  accel_noise_density: 2.8e-3
  gyro_random_walk: 2.0e-5
  accel_random_walk: 4.0e-3
frontend:
  detector:
    type: shi_tomasi
    clahe: false
    min_corner_snr: 3
  klt:
    window_px: 21
    max_fb_error_px: 1.0
    prefilter_sigma_px: 1.5
    highpass_px: 15           # local mean removed: the lamps move with the camera (min_track_snr must stay 0)
    max_flow_deviation_px: 1.5
  weight:
    snr_half: 1.0             # 2.5 elsewhere: here bright snow specks, not floor texture, have the high gradient SNR
estimator:                    # mono: short tracks, scale held by weak landmark priors
  keyframe_interval_s: 0.2
  min_keyframe_interval_s: 0.02
  solver_iterations: 1
  factorization: qr           # with 10-m landmark priors Cholesky finds indeterminate systems
  min_track_observations: 3
  landmark_prior_sigma_m: 10.0  # a 1-m prior holds the scale of the moment each landmark was triangulated
  depth_sigma_m: 0.006        # the sensor's 60 Pa (configs/bench/harbor_turbid.yaml)
census:                       # biological census (docs/census.md): the shipped detector on keyframes
  enabled: true
  min_keyframe_interval_s: 0.3  # bounds the detector's CPU beside the pipeline
  max_depth_m: 3.0            # animals farther than this are too small to classify
