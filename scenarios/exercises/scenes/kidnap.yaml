# scenarios/kidnapped_robot.yaml with AMCL's recovery alphas at Nav2's default 0 in a parameter
# file (params/amcl_no_recovery.yaml) rather than in ``parameters``, so the student's amcl file,
# read after it, decides them. The initial pose stays in ``parameters`` (the exercise's).
# The robot is put down at (10.0, 1.2) facing 115°, where bench/localization.py kidnaps it,
# not at kidnapped_robot.yaml's (7.0, 6.0): from there, with the lidar odometry not fooled by
# the kidnap, the lab profile's recovery converged to a copy of the lab 2.7 m west of the truth
# (the tables repeat) in seeds 0-2, so the reference solution would fail for the map's sake.
name: kidnap
world: ../../../maps/lab_world.yaml
map: ../../../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 90]
localization: amcl
parameter_files: [../params/amcl_no_recovery.yaml]
parameters:
  amcl:
    set_initial_pose: true
    initial_pose: {x: 1.45, y: 1.0, yaw: 1.5707963}
task: {kind: goal, pose: [4.6, 3.6, 0]}
events:
  - {at: 6.0, kind: kidnap, pose: [10.0, 1.2, 115]}
duration: 60
