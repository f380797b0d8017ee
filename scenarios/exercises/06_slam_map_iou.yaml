# Exercise 6: explore the unmapped lab for 30 s with slam_toolbox; the map must match the
# lab's own (free-space IoU). The student submits a slam_toolbox parameter file.
title: Map the lab with SLAM
lesson: ../../static/lessons/exercises/06_slam_map_iou.md
scenario: scenes/map_the_lab.yaml
submission:
  kind: parameters
  file: slam.yaml
  nodes: [slam_toolbox]
checks:
  - {name: free-space IoU against the lab map, metric: map_iou, min: 0.8, points: 8,
     hint: "the mapper rasters only max_laser_range of each scan, and waits minimum_travel_distance between scans"}
  - {name: SLAM pose ATE (m), metric: estimates.slam.ate_rmse_m, max: 0.1, points: 2}
variants:
  - {name: public seed 0, seed: 0}
  - {name: hidden seed 1, seed: 1, visibility: hidden}
  - {name: hidden start, seed: 2, start: [1.45, 1.2, 0], visibility: hidden}
