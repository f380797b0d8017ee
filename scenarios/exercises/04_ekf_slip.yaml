# Exercise 4: the wheels slip (encoder_noise: high). The student's robot_localization EKF
# configuration must make /odometry/filtered beat the wheel odometry alone.
title: Tune the EKF so the fused estimate beats slipping wheels
lesson: ../../static/lessons/exercises/04_ekf_slip.md
scenario: scenes/slip_corridor.yaml
submission:
  kind: ekf
  file: ekf.yaml
  topics: [/RosAria/pose, /laser_odom, /imu/data]
checks:
  - {name: filtered ATE / wheel odometry ATE, ratio: [estimates.filtered.ate_rmse_m,
                                                      estimates.wheel_odometry.ate_rmse_m],
     max: 0.5, points: 5, hint: "fuse a second source of motion that does not slip with the wheels"}
  - {name: filtered ATE (m), metric: estimates.filtered.ate_rmse_m, max: 0.1, points: 3}
  - {name: reached the goal, metric: success, equals: true, points: 2}
variants:
  - {name: public seed 0, seed: 0}
  - {name: hidden seed 1, seed: 1, visibility: hidden}
  - {name: hidden seed 2, seed: 2, visibility: hidden}
