# Wrong: a faster lookahead alone does not make the robot faster; it still aims for 0.5 m/s.
controller_server:
  ros__parameters:
    FollowPath:
      lookahead_dist: 0.8
