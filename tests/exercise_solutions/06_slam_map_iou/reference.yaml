# Reference: raster 12 m of each scan and process one every 0.2 m of travel.
slam_toolbox:
  ros__parameters:
    max_laser_range: 12.0
    minimum_travel_distance: 0.2
