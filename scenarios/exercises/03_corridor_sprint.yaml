# Exercise 3: tune Nav2's controller so the robot runs the 6.55 m of the south corridor in
# 11 s of simulated time, without touching anything. Submitted: a ROS 2 parameter file for
# controller_server (regulated pure pursuit).
title: Tune the controller for a corridor sprint
lesson: ../../static/lessons/exercises/03_corridor_sprint.md
scenario: scenes/corridor_sprint.yaml
submission:
  kind: parameters
  file: nav2_sprint.yaml
  nodes: [controller_server]
checks:
  - {name: reached the goal, metric: success, equals: true, points: 3}
  - {name: time to the goal (s), metric: sim_time_s, max: 11.0, points: 4,
     hint: "FollowPath.desired_linear_vel is the speed regulated pure pursuit aims for"}
  - {name: collisions, metric: collisions, max: 0, points: 3}
variants:
  - {name: public seed 0, seed: 0}
  - {name: hidden seed 1, seed: 1, visibility: hidden}
  - {name: hidden goal, seed: 2, goal: [8.0, 1.2, 0], visibility: hidden}
