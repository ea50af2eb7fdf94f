# KEPT EARLIER SET: config/unicycle_robust.yaml before its certification over
# config/regions/unicycle.yaml (issue 17). The README's "Robust law" unicycle figures and
# docs/law_scaling.md were measured on it (scripts/robust_study.py, scripts/law_scaling_study.py
# use this file). On the region it passes 0 % (169 non-finite runs, 31 plant errors: the
# noise of up to 0.1 % of J0, see config/unicycle_robust.yaml's header). No uhat_limit or
# command_limit: kept as measured.
# Acceleration-controlled unicycle, source seeking, ROBUST law ("spin" mode): the paper's Table 3
# plant values (exactly as in config/unicycle.yaml). Design after Zhang, Arnold, Ghods,
# Siranosian & Krstic (2007): keep the vehicle turning at a constant rate Omega and seek on the
# forward channel only.
#   angular axis: C = A = 0 and bias = d_omega * Omega = 0.1 * 2.0 = 0.2 rad/s^2, which holds
#                 the turn at Omega = 2 rad/s (W' = -d_omega W + bias; from W(0) = 3 rad/s it
#                 settles with the time constant 1/d_omega = 10 s);
#   linear axis:  ESC-VS with the Table 3 values (c2, a2, k, omega), demodulation phase pi.
# Averaging (README "Robust law"): the dither displaces the vehicle along its heading h(t),
# which turns at Omega, so the demodulated J is -(k a/2) grad J . h(t), a sinusoid at Omega.
# uhat integrates it (-90 deg) and the forward speed integrates c*uhat (another
# atan(Omega/d_v) ~ 84 deg): v comes back ~180 deg late, +grad J . h, and the mean drift
# <v h> = +(k a c / (4 Omega^2)) grad J climbs J. demod_phase = pi reverses that lag:
#   p' = -(k a c / (4 Omega^2)) grad J,  i.e. |p - p*| ~ exp(-k a c t / (2 Omega^2)).
# Omega trades speed against the averaging: the rate grows as 1/Omega^2 (Omega = 3: 8.7e-3 1/s,
# too slow for the targets; Omega = 2: 2.0e-2 1/s), and Omega = 1 no longer converges.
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
    bias: [0.2, 0.0]                         # holds the turn at Omega = 2 rad/s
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
