# SLAM exploration of the unmapped lab: no map (map: null), slam_toolbox's online async mapper
# builds /map from the scans (localization: slam), and frontier exploration (Session.explore,
# as explore_lite) drives the robot to the nearest unexplored edge, again and again, for a
# minute. results.json's map_iou is the free-space IoU of the map built against the lab's
# map_server map; map.png shows it.
name: explore_lab
world: ../maps/lab_world.yaml
map: null
people: false
seed: 0
start: [1.45, 1.0, 90]
localization: slam
task: {kind: explore}
duration: 60
end: duration
