# Simulated blackout (configs/bench/blackout.yaml): tank-like stereo with 2 s of near-black frames.
# Only what differs from default.yaml; docs/configuration.md has the measurements behind the values.
base: default.yaml
name: blackout
imu:
  gyro_noise_density: 1.7e-4
  gyro_random_walk: 1.9e-5
frontend:
  # stereo.tracked_forward_only stays false here: the dark mud after the blackout needs the backward check
  ransac:
    use_rotation_prior: true    # 2-point RANSAC with the gyro rotation: the 5-point one ran to its cap in the dark
