# A blocked corridor: the robot heads east along the south corridor; 6 s in, a 1.85 m wall the
# map does not know closes it 1.2 m ahead of the robot. The local costmap sees it too late for
# the controller, which fails; the recovery tree (clear costmaps, spin, wait, back up) runs
# and the planner then finds the way round, under the first row of tables (a lidar at 0.3 m
# sees only their legs). Expected: succeeded after 3 recoveries, no collision.
name: blocked_corridor
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 0]
localization: ground_truth
task: {kind: goal, pose: [8.0, 1.0, 0]}
events:
  - {at: 6.0, kind: obstacle, center: [5.2, 0.95], size: [0.3, 1.85]}
duration: 60
