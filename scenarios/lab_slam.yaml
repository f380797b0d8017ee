# The lab without a map: slam_toolbox's online async mapper (core/estimation/slam) builds /map
# while the robot drives, and publishes map → odom; the costmaps' static layers take the
# growing /map. The SLAM map frame is the world's (map_start_pose = the robot's start).
# slam_toolbox's own mapper_params_online_async.yaml loads unmodified too: add it to
# parameter_files.
name: lab_slam
world: ../maps/lab_world.yaml
map: null
robot: ../urdf/p3dx.urdf
lidar: rplidar_a2
encoder_noise: low
people: true
seed: 0
start: [1.45, 1.0, 90]
localization: slam
parameters:
  slam_toolbox:
    map_update_interval: 1.0   # the page shows the grid grow once a second (default 10 s)
    transform_timeout: 0.2     # as mapper_params_online_async.yaml
