# Simulated tank crosshatch (configs/bench/tank_revisit.yaml): the tank_survey rig and settings,
# lanes and lanes across them; loop closure (docs/loop_closure.md) and the census on, so animals
# seen again from another heading are merged after the loop's correction (docs/census.md, M6).
base: default.yaml
name: tank_revisit
imu:
  gyro_noise_density: 1.7e-4
  gyro_random_walk: 1.9e-5
frontend:
  detector:
    min_corner_snr: 3
  klt:
    prefilter_sigma_px: 1.0
    max_flow_deviation_px: 1.0
  stereo:
    tracked_forward_only: true
loop:
  enabled: true
  min_age_s: 10.0             # the crossings come back within a minute
census:
  enabled: true
  min_keyframe_interval_s: 0.3
  max_depth_m: 3.0
