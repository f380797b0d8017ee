# Wrong: more particles, but still no random injection (alphas 0): the cloud never leaves
# the place the robot was taken from.
amcl:
  ros__parameters:
    max_particles: 5000
