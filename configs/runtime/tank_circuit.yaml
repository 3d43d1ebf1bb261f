# Simulated tank circuit (configs/bench/tank_circuit.yaml): the tank_survey rig and settings
# (configs/runtime/tank_survey.yaml), laps that revisit the start; loop closure on
# (docs/loop_closure.md has the measurements).
base: default.yaml
name: tank_circuit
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
census:                       # biological census (docs/census.md): the shipped detector on keyframes
  enabled: true
  min_keyframe_interval_s: 0.3  # bounds the detector's CPU beside the pipeline
  max_depth_m: 3.0            # animals farther than this are too small to classify
