<?xml version="1.0"?>
<!-- Small survey AUV (the paper's vehicle class): hull, IMU, a tilting camera mount with a
     stereo pair (12 cm baseline) and two LED lamps beside it.
     Frames: base_link FLU (x forward, y left, z up); camera links are OPTICAL frames
     (x right, y down, z forward); lamp links shine along their +z.
     The body frame of the toolkit is imu_link (docs/conventions.md: b = IMU). -->
<robot name="auv_stereo">
  <link name="base_link"/>
  <link name="imu_link"/>
  <link name="camera_mount"/>
  <link name="cam0_optical"/>
  <link name="cam1_optical"/>
  <link name="light0"/>
  <link name="light1"/>
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/><child link="imu_link"/>
    <origin xyz="0.05 0.0 0.02" rpy="0 0 0"/>
  </joint>
  <!-- camera tilt: 0 looks forward, +pi/2 looks straight down; set by the scene config -->
  <joint name="camera_tilt" type="revolute">
    <parent link="base_link"/><child link="camera_mount"/>
    <origin xyz="0.42 0.0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.66" effort="1" velocity="1"/>
  </joint>
  <!-- optical frame from FLU: z_opt = x_mount, x_opt = -y_mount, y_opt = -z_mount -->
  <joint name="cam0_joint" type="fixed">
    <parent link="camera_mount"/><child link="cam0_optical"/>
    <origin xyz="0.0 0.06 0.0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <joint name="cam1_joint" type="fixed">
    <parent link="camera_mount"/><child link="cam1_optical"/>
    <origin xyz="0.0 -0.06 0.0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <!-- lamps 25 cm either side, beams along the cameras' axes, toed-in 5 deg -->
  <joint name="light0_joint" type="fixed">
    <parent link="camera_mount"/><child link="light0"/>
    <origin xyz="-0.02 0.25 0.03" rpy="-1.5707963267948966 0 -1.658"/>
  </joint>
  <joint name="light1_joint" type="fixed">
    <parent link="camera_mount"/><child link="light1"/>
    <origin xyz="-0.02 -0.25 0.03" rpy="-1.5707963267948966 0 -1.484"/>
  </joint>
</robot>
