# The seed report's setup: wheel + lidar odometry fused by ekf_filter_node (params/ekf.yaml),
# nav2_amcl on the lab map, and a round of goals past the tables and back to the door.
# `navlab run seed_report` scores each estimate against ground truth (results.json, plots).
name: seed_report
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
robot: ../urdf/p3dx.urdf
lidar: rplidar_a2
encoder_noise: low
people: true
seed: 0
start: [1.45, 1.0, 90]
localization: amcl
odometry: ekf
ekf: params/ekf.yaml
parameters:
  amcl:
    set_initial_pose: true
    initial_pose: {x: 1.45, y: 1.0, yaw: 1.5707963}
task:
  kind: goals
  poses:
    - [4.6, 3.6, 0]
    - [7.5, 1.0, -90]
    - [1.45, 1.2, 180]
duration: 60
end: task
