# HAUD (Song et al., IEEE Sensors 2021): ZED2 stereo 672x376 @ 30 Hz, IMU 400 Hz,
# motion capture 150 Hz. The dataset's topic names are not published in any source we could
# reach: these are the ZED ROS wrapper's defaults and a VRPN mocap client. Copy this file and
# edit the topics for your bags (`rosbag info` lists them); pass it with --topic-map.
name: haud
cameras:
  - image: /zed2/zed_node/left/image_rect_gray     # sensor_msgs/Image mono8 (rectified)
    camera_info: /zed2/zed_node/left/camera_info
    frame_id: zed2_left_camera_optical_frame
  - image: /zed2/zed_node/right/image_rect_gray
    camera_info: /zed2/zed_node/right/camera_info
    frame_id: zed2_right_camera_optical_frame
imu: /zed2/zed_node/imu/data                       # sensor_msgs/Imu, 400 Hz
pressure: ""                                       # no pressure sensor in HAUD
groundtruth: /vrpn_client_node/zed2/pose           # geometry_msgs/PoseStamped, 150 Hz
groundtruth_frame: b                               # the mocap body is taken as the IMU frame
image_transport: raw
imu_frame_id: zed2_imu_link
# Rig when no Kalibr file is given: intrinsics and baseline from camera_info, these for the rest.
# ZED2 nominal (IMU axes x fwd, y left, z up; left optical frame z fwd, x right, y down;
# lever arm left as zero): replace with a Kalibr calibration of your unit where you have one.
T_b_c0:
  - [0.0, 0.0, 1.0, 0.0]
  - [-1.0, 0.0, 0.0, 0.0]
  - [0.0, -1.0, 0.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
imu_noise:   # nominal values of a consumer MEMS IMU (not measured on HAUD): calibrate yours
  gyro_noise_density: 8.6e-5
  accel_noise_density: 1.4e-3
  gyro_random_walk: 2.2e-6
  accel_random_walk: 8.0e-5
  rate_hz: 400.0
