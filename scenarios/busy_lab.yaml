# A busy lab: the three people of the world walk their loops through the aisles and gaps while
# the robot follows waypoints across their paths (nav2's waypoint_follower). The costmaps see
# them only through the lidar; the controller slows and the planner replans around them.
name: busy_lab
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
people: true
seed: 1
start: [1.45, 1.0, 90]
localization: ground_truth
task:
  kind: waypoints
  poses:
    - [3.1, 3.6, 0]
    - [6.0, 3.6, 0]
    - [8.4, 5.5, 90]
duration: 60
