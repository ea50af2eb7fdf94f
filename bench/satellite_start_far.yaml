# A start inside config/regions/satellite.yaml for bench/fault_matrix.py --start: a 113 deg
# rotation, q0 = [0.3, -0.6, 0.5, 0.55] (scalar last), the start from which the earlier satellite
# sets wandered for 600 s. config/satellite_robust.yaml settles from here offline in about 38 s
# (J below 1 % of J0; J0 = 0.70), against 111 s from its own start, so a fault at 10 s falls in
# the transient and one at 60 s after convergence, each with the issue's 60 s recovery window.
satellite_sim:
  ros__parameters:
    q0: [0.3, -0.6, 0.5, 0.55]
