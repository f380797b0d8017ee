# Nav2's default recovery alphas (0: AMCL never injects random particles).
amcl:
  ros__parameters:
    recovery_alpha_slow: 0.0
    recovery_alpha_fast: 0.0
