# scenarios/kidnapped_robot.yaml with AMCL's recovery alphas at Nav2's default 0 in a parameter
# file (params/amcl_no_recovery.yaml) rather than in ``parameters``, so the student's amcl file,
# read after it, decides them. The initial pose stays in ``parameters`` (the exercise's).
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
  - {at: 6.0, kind: kidnap, pose: [7.0, 6.0, 180]}
duration: 60
