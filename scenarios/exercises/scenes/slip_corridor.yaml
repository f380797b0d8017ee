# Heavy wheel slip on the way down the south corridor: encoder_noise high, and an EKF whose
# starting configuration (params/ekf_wheel_only.yaml) fuses the wheel odometry alone.
name: slip_corridor
world: ../../../maps/lab_world.yaml
map: ../../../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 0]
encoder_noise: high
localization: ground_truth
odometry: ekf
ekf: ../params/ekf_wheel_only.yaml
task: {kind: goal, pose: [8.0, 1.0, 0]}
duration: 30
