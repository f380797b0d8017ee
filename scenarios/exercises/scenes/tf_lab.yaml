# The TF exercise's scene: the lab, the robot standing at its start; half a second is enough
# for robot_state_publisher's /tf_static and the first odom → base_footprint.
name: tf_lab
world: ../../../maps/lab_world.yaml
map: ../../../maps/lab.yaml
people: false
seed: 0
start: [1.45, 1.0, 90]
localization: ground_truth
navigation: false
duration: 0.5
end: duration
