# The south corridor, clear: NavigateToPose from (1.45, 1.0) to (8.0, 1.0), 6.55 m east.
name: corridor_sprint
world: ../../../maps/lab_world.yaml
map: ../../../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 0]
localization: ground_truth
task: {kind: goal, pose: [8.0, 1.0, 0]}
duration: 40
