# Exercise 2: a wall the map does not know closes the south corridor 6 s in. The student's
# navigation tree must recover (clear the costmaps, back up, replan) and reach the goal.
title: Recover from a blocked corridor
lesson: ../../static/lessons/exercises/02_blocked_corridor_recovery.md
scenario: ../blocked_corridor.yaml
submission: {kind: tree, file: recovery.xml}
duration: 60
checks:
  - {name: reached the goal, metric: success, equals: true, points: 4,
     hint: "a RecoveryNode round the navigation, with ClearEntireCostmap and BackUp as its recovery"}
  - {name: distance from the goal at the end, metric: final_goal_error_m, max: 0.5, points: 3}
  - {name: collisions, metric: collisions, max: 0, points: 3}
variants:
  - {name: public seed 0, seed: 0}
  - {name: hidden seed 1, seed: 1, visibility: hidden}
  - {name: hidden goal, seed: 2, goal: [8.0, 1.3, 0], visibility: hidden}
