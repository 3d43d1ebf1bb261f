# AQUALOC ROS 1 bags (Ferrera et al., IJRR 2019), topics as published.
# The rig comes from the Kalibr files of the site's *_calibration_files/ folder; ground truth
# from new_*_colmap_traj_sequence_0N.txt, joined by image index (docs/datasets.md).
name: aqualoc
cameras:
  - image: /camera/image_raw          # sensor_msgs/Image mono8
    camera_info: /camera/camera_info
    frame_id: camera
imu: /rtimulib_node/imu               # sensor_msgs/Imu (orientation all zeros)
pressure: /barometer_node/pressure    # sensor_msgs/FluidPressure
depth: /barometer_node/depth          # sensor_msgs/FluidPressure, depth in m in fluid_pressure
groundtruth: ""
image_transport: raw
imu_frame_id: imu
# /rtimulib_node/mag and /barometer_node/temperature are published too; not used.
