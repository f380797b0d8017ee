# Wrong: scans processed more often, but still only 2 m of each rastered: the map stays a
# thin band round the robot's path.
slam_toolbox:
  ros__parameters:
    minimum_travel_distance: 0.2
