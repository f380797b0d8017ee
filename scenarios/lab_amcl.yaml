# The lab with nav2_amcl: map → odom from the particle filter on the lab map, not from truth.
# AMCL's parameters are the amcl block of params/nav2_params.yaml (Nav2 jazzy's, with the lab
# profile); it starts at the robot's start pose, as a user's first 2D Pose Estimate would put
# it (drag another one in the Localization tab, or try Global localization / Kidnap robot).
name: lab_amcl
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
robot: ../urdf/p3dx.urdf
lidar: rplidar_a2
encoder_noise: low
people: true
seed: 0
start: [1.45, 1.0, 90]
localization: amcl
parameters:
  amcl:
    set_initial_pose: true
    initial_pose: {x: 1.45, y: 1.0, yaw: 1.5707963}
