# EuRoC MAV (ASL, stereo 752x480 @ 20 Hz, ADIS16448 IMU @ 200 Hz): the defaults.
base: default.yaml
name: euroc
