# Exercise 1: where is the laser? The student's Python function composes the robot's TF tree
# (handed over as a shuffled list of transforms) and is compared with tf2's own lookup, for
# the laser in base_link and in map. The hidden variants start the robot elsewhere, turned.
title: "Where is the laser? Compose the TF tree"
lesson: ../../static/lessons/exercises/01_tf_laser_pose.md
scenario: scenes/tf_lab.yaml
submission:
  kind: python
  file: laser_pose.py
  function: laser_pose      # laser_pose(transforms, target, source) -> [x, y, z, yaw]
  timeout_s: 10
  memory_mb: 768
checks:
  - {name: laser in base_link (position), metric: base_link_position_error_m, max: 0.001, points: 2}
  - {name: laser in base_link (yaw), metric: base_link_yaw_error_deg, max: 0.1, points: 1}
  - {name: laser in map (position), metric: map_position_error_m, max: 0.001, points: 2,
     hint: "rotate each child's translation by its parent's orientation before adding it"}
  - {name: laser in map (yaw), metric: map_yaw_error_deg, max: 0.1, points: 1}
variants:
  - {name: public start, seed: 0}
  - {name: hidden start 1, seed: 1, start: [4.0, 2.0, -135], visibility: hidden}
  - {name: hidden start 2, seed: 2, start: [6.5, 5.5, 30], visibility: hidden}
