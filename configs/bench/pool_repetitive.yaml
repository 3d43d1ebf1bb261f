# HAUD-like pool: ZED2-like stereo 672x376 @ 30 Hz (12 cm baseline), IMU 400 Hz; clear blue
# water over identical tiles with lane lines (repetitive texture: a trap for place recognition).
name: pool_repetitive
description: "stereo over a tiled pool: repetitive texture, clear blue water"
duration_s: 180.0
short_duration_s: 2.0
rig:
  urdf: configs/rigs/auv_stereo.urdf
  camera_tilt_deg: 40.0
  camera_rate_hz: 30.0
  colour: true
  cameras:
    - {link: cam0_optical, width: 672, height: 376, fx: 265.0, fy: 265.0, cx: 335.5, cy: 187.5,
       distortion_model: radtan, distortion: [-0.04, 0.01, 0.0, 0.0]}
    - {link: cam1_optical, width: 672, height: 376, fx: 265.0, fy: 265.0, cx: 335.5, cy: 187.5,
       distortion_model: radtan, distortion: [-0.04, 0.01, 0.0, 0.0]}
  imu: {rate_hz: 400.0, gyro_noise_density: 1.4e-4, accel_noise_density: 1.6e-3,
        gyro_random_walk: 1.5e-5, accel_random_walk: 2.5e-3, gyro_bias_sigma: 2.0e-3, accel_bias_sigma: 2.0e-2}
  pressure: {rate_hz: 25.0, noise_pa: 30.0}
water:
  beta_per_m: [0.38, 0.07, 0.045]
  veil_rgb: [0.04, 0.30, 0.46]
  surface_z_m: 2.4
  ambient_rgb: [0.30, 0.62, 0.72]
  snow_per_m3: 15.0
  scatter_albedo: 0.3
lights: {intensity: 0.4, cone_half_angle_deg: 45.0}
seabed:
  size_m: [25.0, 12.0]
  texture: tiles
  relief_m: 0.0
  texel_m: 0.01
  weak_texture_fraction: 0.0
  tile_m: 0.25
  walls_height_m: 2.4
animals:
  counts: {}
trajectory:
  speed_mps: 0.35
  altitude_m: 1.2
  lanes: 4
  lane_spacing_m: 2.0
  margin_m: 2.5
  revisit: true
render: {exposure_s: 0.006, gain: 0.9, read_noise: 0.005, shot_noise: 0.0012, vignetting: 0.3, blur_taps: 3}
