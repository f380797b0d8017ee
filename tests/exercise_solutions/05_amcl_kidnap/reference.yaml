# Reference: the lab profile's recovery alphas. When the scans stop agreeing with the cloud,
# the fast average of the weights drops below the slow one and AMCL injects random particles.
amcl:
  ros__parameters:
    recovery_alpha_slow: 0.05
    recovery_alpha_fast: 0.5
