# harbor_turbid's rig, water and floor flown along a real ROV's path: AQUALOC harbour sequence 01's
# ground truth (in the shared data, never in the repository), placed over the floor as
# docs/simulator.md says (pattern recorded): its speed changes, turns and heave.
name: harbor_aqualoc
description: "mono fisheye + IMU + pressure over a turbid harbour floor, along AQUALOC harbour 01's real path"
duration_s: 229.0
short_duration_s: 3.0
rig:
  urdf: configs/rigs/auv_mono.urdf
  camera_tilt_deg: 45.0
  camera_rate_hz: 20.0
  colour: false
  cameras:
    - {link: cam0_optical, width: 640, height: 512, fx: 290.0, fy: 290.0, cx: 319.5, cy: 255.5,
       distortion_model: equidistant, distortion: [-0.012, 0.004, -0.001, 0.0]}
  imu: {rate_hz: 200.0, gyro_noise_density: 2.4e-4, accel_noise_density: 2.8e-3,
        gyro_random_walk: 2.0e-5, accel_random_walk: 4.0e-3, gyro_bias_sigma: 3.0e-3, accel_bias_sigma: 3.0e-2}
  pressure: {rate_hz: 15.0, noise_pa: 60.0}
water:
  beta_per_m: [0.80, 0.42, 0.38]
  veil_rgb: [0.05, 0.33, 0.42]
  surface_z_m: 8.0
  ambient_rgb: [0.08, 0.40, 0.50]
  snow_per_m3: 400.0
  scatter_albedo: 0.8
lights: {intensity: 2.5, cone_half_angle_deg: 30.0}
seabed:
  size_m: [26.0, 14.0]
  texture: harbour
  relief_m: 0.25
  texel_m: 0.015
  weak_texture_fraction: 0.35
animals:
  counts: {starfish: 18, sea_urchin: 14}
  clustered: false
trajectory:
  pattern: recorded
  recorded_path: aqualoc_harbor01_gt/sequence_01_gt.txt
  recorded_frame_rate_hz: 20.0
  speed_mps: 0.25  # unused by a recorded path (it keeps its own speeds)
  altitude_m: 1.6
  lanes: 1
  lane_spacing_m: 1.0
  margin_m: 2.0
  revisit: false
  wobble_deg: 2.5
render: {exposure_s: 0.012, gain: 1.0, read_noise: 0.01, shot_noise: 0.002, vignetting: 0.5, blur_taps: 3}
