# The EKF exercise's starting point: robot_localization's ekf_filter_node fusing the wheel
# odometry (/RosAria/pose) alone. Under heavy slip its estimate drifts as the wheels do.
ekf_filter_node:
  ros__parameters:
    frequency: 30.0
    sensor_timeout: 0.1
    two_d_mode: true
    publish_tf: true
    map_frame: map
    odom_frame: odom
    base_link_frame: base_footprint
    world_frame: odom
    odom0: /RosAria/pose
    odom0_config: [true,  true,  true,
                   false, false, false,
                   false, false, false,
                   false, false, true,
                   false, false, false]
    odom0_differential: true
laser_scan_matcher:
  ros__parameters:
    base_frame: base_footprint
    odom_frame: odom
    laser_frame: laser
    publish_odom: /laser_odom
    publish_tf: false
wheel_odometry:
  ros__parameters:
    publish_tf: false
