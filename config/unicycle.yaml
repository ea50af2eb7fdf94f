# Config kind: paper reproduction (Table 3, kept exactly).
# Acceleration-controlled unicycle, source seeking: the paper's Table 3, values exactly as printed.
# Reading: entry 1 (a1, c1) drives the angular acceleration (torque.z), entry 2 (a2, c2) the
# linear acceleration (force.x), in the order of the paper's q = [W, v]. Unit inertia and mass.
escvs_controller:
  ros__parameters:
    C: [0.4, 2.4]
    A: [4.0e-5, 5.2e-3]
    k: 12.5
    omega: 50.0                              # [rad/s]
    e: 0.0                                   # no high-pass filter (the table lists none)
    h0: 0.0
    uhat0: 0.0
    axes: [torque.z, force.x]
    input_scale: [1.0, 1.0]
    rate_hz: 1000.0
    frame_id: base_link

unicycle_sim:
  ros__parameters:
    d_v: 0.2                                 # [1/s]
    d_omega: 0.1                             # [1/s]
    position0: [2.0, 2.0]                    # x(0), y(0) [m]
    heading0: 0.0                            # not in the paper: this package's reading [rad]
    target: [1.0, 1.0]                       # x_d, y_d [m]
    v0: 0.0                                  # [m/s]
    omega0: 3.0                              # W(0) [rad/s]
    dt: 0.001
    duration_s: 200.0
