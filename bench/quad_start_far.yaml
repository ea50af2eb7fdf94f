# A start inside config/regions/quad.yaml for bench/fault_matrix.py --start: yaw 57 deg, pitch
# 34 deg, roll -46 deg (J0 = 2.0). From the configs' own start (J0 = 0.14) 1 % of J0 is about the
# dither's ripple floor of J (1e-3 to 2e-3), so "recovered below 1 % of J0" would measure the
# ripple, not the fault; from here 1 % of J0 is 0.02, ten times that floor.
quadcopter_sim:
  ros__parameters:
    euler0: [1.0, 0.6, -0.8]
