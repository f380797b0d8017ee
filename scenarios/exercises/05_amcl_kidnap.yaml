# Exercise 5: 6 s into its trip the robot is picked up and put down across the lab. The
# student's amcl parameter file must let AMCL find it again so the goal is still reached.
title: Make AMCL survive a kidnap
lesson: ../../static/lessons/exercises/05_amcl_kidnap.md
scenario: scenes/kidnap.yaml
submission:
  kind: parameters
  file: amcl.yaml
  nodes: [amcl]
checks:
  - {name: reached the goal, metric: success, equals: true, points: 4,
     hint: "AMCL only injects random particles when recovery_alpha_fast > recovery_alpha_slow > 0"}
  - {name: distance from the goal at the end, metric: final_goal_error_m, max: 0.5, points: 4}
  - {name: collisions, metric: collisions, max: 0, points: 2}
variants:
  - {name: public seed 0, seed: 0}
  - {name: hidden seed 1, seed: 1, visibility: hidden}
  - {name: hidden seed 2, seed: 2, visibility: hidden}
