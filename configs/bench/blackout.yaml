# The tank survey with a 2 s lighting failure mid-run (near-black, noisy frames): the
# estimator must coast on the IMU and recover.
name: blackout
description: "tank survey whose lights fail for 2 s mid-run: near-black frames"
duration_s: 120.0
short_duration_s: 4.0
blackout_s: 2.0
rig:
  urdf: configs/rigs/auv_stereo.urdf
  camera_tilt_deg: 35.0
  camera_rate_hz: 20.0
  colour: true
  cameras:
    - {link: cam0_optical, width: 640, height: 480, fx: 460.0, fy: 460.0, cx: 319.5, cy: 239.5,
       distortion_model: radtan, distortion: [-0.12, 0.03, 0.0002, -0.0001]}
    - {link: cam1_optical, width: 640, height: 480, fx: 460.0, fy: 460.0, cx: 319.5, cy: 239.5,
       distortion_model: radtan, distortion: [-0.12, 0.03, 0.0002, -0.0001]}
  imu: {rate_hz: 200.0, gyro_noise_density: 1.7e-4, accel_noise_density: 2.0e-3,
        gyro_random_walk: 1.9e-5, accel_random_walk: 3.0e-3, gyro_bias_sigma: 2.0e-3, accel_bias_sigma: 2.0e-2}
  pressure: {rate_hz: 20.0, noise_pa: 40.0}
water:
  beta_per_m: [0.45, 0.16, 0.22]
  veil_rgb: [0.10, 0.42, 0.26]
  surface_z_m: 2.0
  ambient_rgb: [0.20, 0.55, 0.35]
  snow_per_m3: 60.0
  scatter_albedo: 0.5
lights: {intensity: 1.2, cone_half_angle_deg: 40.0}
seabed:
  size_m: [23.0, 8.0]
  texture: mud
  relief_m: 0.06
  texel_m: 0.008
  weak_texture_fraction: 0.25
  walls_height_m: 2.0
animals:
  counts: {sea_cucumber: 30, sea_urchin: 30, scallop: 24}
  clustered: true
trajectory:
  speed_mps: 0.4
  altitude_m: 1.0
  lanes: 4
  lane_spacing_m: 1.6
  margin_m: 1.5
  revisit: true
render: {exposure_s: 0.008, gain: 1.0, read_noise: 0.006, shot_noise: 0.0015, vignetting: 0.35, blur_taps: 3}
