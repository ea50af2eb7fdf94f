# Acceleration-controlled unicycle, source seeking, ROBUST law ("spin" mode): the paper's Table 3
# plant values (exactly as in config/unicycle.yaml). Design after Zhang, Arnold, Ghods,
# Siranosian & Krstic (2007): keep the vehicle turning at a constant rate and seek on the
# forward channel only.
#   angular axis: C = A = 0 and bias = d_omega * Omega = 0.1 * 3.0 = 0.3 rad/s^2, which holds
#                 the spin at its initial Omega = 3 rad/s (W' = -d_omega W + bias);
#   linear axis:  ESC-VS with the Table 3 values, demodulation phase pi.
# The phase is chosen by measurement, not yet derived from the averaged system (README "Robust
# law", open point): phi = 0 ends 3.3 m away at 200 s; phi = +-(pi - 0.24) and +-pi/2 diverge;
# phi = pi converges (0.69 m at 60 s, 0.20 m at 200 s: the targets 0.5 m / 0.1 m are not met).
# Reading: entry 1 (a1, c1) drives the angular acceleration (torque.z), entry 2 (a2, c2) the
# linear acceleration (force.x), in the order of the paper's q = [W, v]. Unit inertia and mass.
escvs_controller:
  ros__parameters:
    C: [0.0, 2.4]                            # angular channel not seeking (Table 3: c1 = 0.4)
    A: [0.0, 5.2e-3]                         # (Table 3: a1 = 4e-5)
    k: 12.5
    omega: 50.0                              # [rad/s]
    e: 0.0                                   # no high-pass filter (the table lists none)
    h0: 0.0
    uhat0: 0.0
    axes: [torque.z, force.x]
    input_scale: [1.0, 1.0]
    rate_hz: 1000.0
    frame_id: base_link
    # robust options (off in config/unicycle.yaml)
    bias: [0.3, 0.0]                         # holds the spin at 3 rad/s
    demod_phase: 3.141592653589793           # [rad]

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
