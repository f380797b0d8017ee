# The kidnapped robot: AMCL tracks the robot on its way to a goal; 6 s in, the robot is picked
# up and put down across the lab without odometry or AMCL knowing. The lab profile's
# recovery_alpha_slow / _fast (Nav2's default: 0, no random particles at all) inject random
# particles, but within the run AMCL does not find the robot again: Nav2 reports SUCCEEDED at
# where it believes the goal is, while results.json's final_goal_error_m shows the robot is
# metres away, and errors.png shows every estimate's error jump at 6 s. Try
# Session.reinitialize_global_localization() after the kidnap to watch it recover.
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
task: {kind: goal, pose: [4.6, 3.6, 0]}
events:
  - {at: 6.0, kind: kidnap, pose: [7.0, 6.0, 180]}
duration: 40
