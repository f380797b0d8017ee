# Reference: regulated pure pursuit aims for 0.9 m/s (the P3DX's velocity smoother allows it).
controller_server:
  ros__parameters:
    FollowPath:
      desired_linear_vel: 0.9
