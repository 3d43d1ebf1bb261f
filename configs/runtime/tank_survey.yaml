# Simulated tank survey (configs/bench/tank_survey.yaml): stereo 640x480 @ 20 Hz, IMU 200 Hz, pressure.
# Only what differs from default.yaml; docs/configuration.md has the measurements behind the values.
base: default.yaml
name: tank_survey
imu:
  gyro_noise_density: 1.7e-4
  gyro_random_walk: 1.9e-5
frontend:
  detector:
    min_corner_snr: 3         # corner strength / noise's (image_filter.h)
  klt:
    prefilter_sigma_px: 1.0   # Gaussian before tracking and detection (noise, 1-px snow)
    max_flow_deviation_px: 1.0  # vs the median flow of the nearest tracks (snow, locked tracks)
  stereo:
    tracked_forward_only: true  # tracks that kept a stereo depth skip the backward check
census:                       # biological census (docs/census.md): the shipped detector on keyframes
  enabled: true
  min_keyframe_interval_s: 0.3  # bounds the detector's CPU beside the pipeline
  max_depth_m: 3.0            # animals farther than this are too small to classify
