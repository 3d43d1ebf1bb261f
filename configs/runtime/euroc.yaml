# EuRoC MAV (ASL, stereo 752x480 @ 20 Hz, ADIS16448 IMU @ 200 Hz). Every key is required.
# Loaded by both runtime_cpp (RuntimeOptions) and hybrid_vio.config (RuntimeConfig).
name: euroc
imu:                          # Kalibr / EuRoC units (docs/conventions.md)
  gyro_noise_density: 1.6968e-4   # rad/s/sqrt(Hz)
  accel_noise_density: 2.0e-3     # m/s^2/sqrt(Hz)
  gyro_random_walk: 1.9393e-5     # rad/s^2/sqrt(Hz)
  accel_random_walk: 3.0e-3       # m/s^3/sqrt(Hz)
  integration_sigma: 1.0e-8       # m/s^2
  gravity_mps2: 9.81
smoother:
  lag_s: 2.0                  # fixed-lag window (method.md M5)
frontend:                     # runtime_cpp/include/hvio/frontend/frontend_options.h documents each key
  detector:
    type: fast                # fast | shi_tomasi, run per grid cell
    max_features: 150
    grid_cols: 8
    grid_rows: 6
    fast_threshold: 20        # grey levels
    fast_threshold_min: 6     # second pass in cells the first left empty (weak texture)
    shi_tomasi_quality: 0.01
    min_distance_px: 12.0
    border_px: 10
    clahe: true               # contrast normalisation (CLAHE) before detection only
    clahe_clip_limit: 2.0
    clahe_tiles: 8
    min_corner_snr: 0.0       # corner strength / noise's (image_filter.h); 0 = off
  klt:
    window_px: 15
    pyramid_levels: 3
    max_iterations: 20
    epsilon: 0.02
    max_fb_error_px: 0.5      # forward-backward ("perceptual asymmetry") threshold
    normalise_brightness: true  # track on gain/offset-normalised images (evens exposure)
    prefilter_sigma_px: 0.0   # Gaussian before tracking and detection (noise, 1-px snow); 0 = off
    highpass_px: 0            # local mean removed (light fixed to the camera); 0 = off
    max_flow_deviation_px: 0.0  # vs the median flow of the nearest tracks (snow, locked tracks); 0 = off
    flow_deviation_fraction: 0.0  # plus this fraction of the neighbours' flow (fast turns, blur)
    flow_neighbours: 8
    anchor_frames: 0          # refine each track from its anchor frame (no drift), re-anchor after N; 0 = off
    max_anchor_shift_px: 1.0  # anchored vs frame-to-frame position: larger -> dropped
    imu_rotation_prior: false  # true: the gyro rotation since the previous frame seeds KLT
    min_track_snr: 0           # KLT window lambda_min / noise gradient variance; smaller -> dropped; 0 = off
  stereo:
    enabled: true
    max_epipolar_px: 1.5
    max_fb_error_px: 1.0
    min_depth_m: 0.1
    max_depth_m: 60.0
    init_depth_m: 3.0
    pyramid_levels: 3         # left -> right KLT levels (2 is faster where disparities are small)
    tracked_forward_only: false  # true: tracks that kept a stereo depth skip the backward check, and must stay within max_depth_change of it
    max_depth_change: 0.2
  ransac:
    enabled: true
    threshold_px: 1.0
    confidence: 0.99
    max_iterations: 200
    min_points: 10
    use_rotation_prior: false  # true: translation-only RANSAC with the gyro rotation (cheaper, stricter)
  evidence:
    patch_radius_px: 5
    saturation_level: 250
    export_patch_px: 16
  weight:                     # hand-made reliability weight, method.md (M3); values picked on
                              # bench/plane_sequence.py scenes (bench_frontend.py --dump), not on the simulator
    snr_half: 2.5
    sigma_fb_px: 0.1
    sigma_stereo_px: 0.5
    sigma_epipolar_px: 1.0
    young_weight: 0.8
    length_scale_frames: 3.0
    w_min: 0.05
  keyframe:
    min_parallax_px: 12.0
    min_tracked_fraction: 0.6
    max_interval_s: 0.5
  quality:
    min_image_std: 2.0
    max_saturated_fraction: 0.95
    min_signal_to_noise: 1.5    # image std / noise sigma; below: noise only (blackout)
    min_features_warning: 30
estimator:                    # method.md section 1 (runtime_cpp/include/hvio/backend/estimator_options.h)
  keyframe_interval_s: 0.25   # a keyframe at least this often (also through visual gaps)
  min_keyframe_interval_s: 0.14  # front-end keyframes closer than this are folded into pre-integration (mono: 0.02, its tracks are short)
  relinearize_skip: 1
  relinearize_threshold: 0.01  # iSAM2: relinearise a variable once its update exceeds this
  solver_iterations: 2        # iSAM2 steps per keyframe (stereo 2: blackout 2.0 -> 1.4 %; mono 1: more over-fits its short tracks)
  factorization: cholesky           # cholesky | qr (qr: ~4x the back-end time, for weak landmark priors)
  pixel_sigma_px: 1.0         # visual noise: Robust(Huber(huber_k), Isotropic(sigma / sqrt(w)))
  use_huber: true
  huber_k: 1.345
  weight_mode: handmade       # uniform | handmade | learned
  min_weight: 0.05
  min_track_observations: 2
  min_depth_m: 0.2
  max_depth_m: 25.0
  max_reprojection_px: 8.0
  min_features: 12            # fewer tracked features: a visual gap, IMU only
  landmark_prior_sigma_m: 1.0    # prior on a new landmark where it was triangulated
  init_velocity_sigma_mps: 0.3
  init_accel_bias_sigma: 0.05
  init_gyro_bias_sigma: 0.01
  init_imu_window_s: 0.5
  mono_init_window_s: 0.0  # mono: seconds buffered for the visual-inertial alignment at the start; 0 = start from the priors
  estimate_extrinsic: false     # true: camera-IMU T_b_c0 is a variable, prior = calibration with the sigmas below
  extrinsic_rotation_sigma_rad: 0.01
  extrinsic_translation_sigma_m: 0.01
  use_depth: true             # pressure/depth factor where the sequence has pressure
  depth_sigma_m: 0.02
  max_speed_mps: 4.0          # faster: divergence, re-initialise
  max_imu_gap_s: 0.5
inference:
  onnx_library: ""            # empty: $HVIO_ORT_LIBRARY, else the onnxruntime wheel's library
  intra_op_threads: 1
