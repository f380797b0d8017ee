# Frontier exploration of the unmapped lab with slam_toolbox for 30 s, starting from a poor
# mapper configuration (params/slam_start.yaml); the student's slam_toolbox file is read after it.
name: map_the_lab
world: ../../../maps/lab_world.yaml
map: null
people: false
seed: 0
start: [1.45, 1.0, 90]
localization: slam
parameter_files: [../params/slam_start.yaml]
task: {kind: explore}
duration: 30
end: duration
