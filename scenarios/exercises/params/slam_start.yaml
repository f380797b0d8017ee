# A poor starting point for the mapping exercise: the mapper rasters only 2 m of each scan and
# waits for 1.5 m of travel between scans.
slam_toolbox:
  ros__parameters:
    max_laser_range: 2.0
    minimum_travel_distance: 1.5
    map_update_interval: 1.0
