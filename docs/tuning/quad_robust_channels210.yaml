# The structure change of the quadcopter's fourth region tuning (issue 17): yaw on the base dither
# frequency, pitch on 1.18 and roll on 1.73 omega (config/quad_robust.yaml has roll, pitch, yaw on 1, 1.18,
# 1.73, and its yaw dither alone exceeds its 1 N m bound), with the bounded update's J_s x1.4 of that
# set. Laid over config/quad_robust.yaml it passed 182/200 on the region's seed 0
# (the file alone 179/200); the tuning from there is in docs/tuning/quad_robust_region4_space.yaml.
escvs_controller:
  ros__parameters:
    channels: [2, 1, 0]
    bounded_ref: 0.37885
