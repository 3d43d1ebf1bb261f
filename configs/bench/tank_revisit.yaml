# The test tank's floor, rig and water (tank_survey) on a smaller region, flown as a crosshatch:
# three lanes along x, then lanes along y across all of them, so every animal under the lanes is
# seen again from a heading 90 degrees off (the census's revisits; docs/census.md). With loop
# closure on (configs/runtime/tank_revisit.yaml) the crossings are loop candidates too.
name: tank_revisit
description: "stereo crosshatch over a 7 x 6 m patch of the tank: lanes, then lanes across them"
duration_s: 60.0
short_duration_s: 3.0
rig:
  urdf: configs/rigs/auv_stereo.urdf
  camera_tilt_deg: 45.0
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
  beta_per_m: [0.80, 0.17, 0.30]
  veil_rgb: [0.03, 0.40, 0.20]
  surface_z_m: 2.0
  ambient_rgb: [0.075, 0.60, 0.30]
  snow_per_m3: 60.0
  scatter_albedo: 0.5
lights: {intensity: 1.2, cone_half_angle_deg: 40.0}
seabed:
  size_m: [7.0, 6.0]
  texture: sand
  relief_m: 0.06
  texel_m: 0.008
  weak_texture_fraction: 0.25
  walls_height_m: 2.0
animals:
  counts: {sea_cucumber: 10, sea_urchin: 10, scallop: 8}
  clustered: true
trajectory:
  speed_mps: 0.4
  altitude_m: 0.8
  lanes: 3
  lane_spacing_m: 1.2
  margin_m: 1.8
  pattern: crosshatch
render: {exposure_s: 0.008, gain: 0.85, read_noise: 0.006, shot_noise: 0.0015, vignetting: 0.35, blur_taps: 3}
