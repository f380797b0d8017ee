# The kidnapped robot: AMCL tracks the robot on its way to a goal; 6 s in, the robot is picked
# up and put down across the lab without odometry or AMCL knowing. With Nav2's default
# recovery_alpha_slow / _fast of 0 (set here; the lab profile's are 0.05 / 0.5) AMCL injects no
# random particles, so it never finds the robot again: the scans disagree with where AMCL puts
# the robot, the controller fails, recovery after recovery, and the task times out (or ends
# "succeeded" where AMCL believes the goal is) metres from
# its goal (results.json's final_goal_error_m); errors.png shows every estimate's error jump
# at 6 s. Remove the two alphas, or call
# Session.reinitialize_global_localization() after the kidnap, to watch it recover.
name: kidnapped_robot
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 90]
localization: amcl
parameters:
  amcl:
    set_initial_pose: true
    initial_pose: {x: 1.45, y: 1.0, yaw: 1.5707963}
    recovery_alpha_slow: 0.0
    recovery_alpha_fast: 0.0
task: {kind: goal, pose: [4.6, 3.6, 0]}
events:
  - {at: 6.0, kind: kidnap, pose: [7.0, 6.0, 180]}
duration: 40
