# The lab with a simulated IMU (core/sim/imu.py, a Bosch BMI088's noise) and slipping wheels:
# the EKF fuses the gyro's yaw rate as imu0 beside the wheel and lidar odometry. The EKF tab's
# A/B runs the same filter without it (untick B imu0 vyaw) to show what the gyro buys.
name: lab (wheel + IMU, high slip)
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
encoder_noise: high
imu: medium
ekf: params/ekf_wheel_imu.yaml
