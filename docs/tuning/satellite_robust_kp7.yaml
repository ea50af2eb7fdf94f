# PREVIOUS config/satellite_robust.yaml, kept here unchanged (its figures are in the README and
# test/test_averaging_options.py) when that file became the set certified over the satellite's
# region of initial states (issue 17). Without uhat/command limits, as it was measured.
# Satellite attitude ESC-VS with three reaction wheels, ROBUST law: the paper's Table 1 plant
# values (exactly as in config/satellite.yaml); law changes, and why (README "Why the satellite's
# averaged loop was marginal"):
#   e = 0        the high-pass filter is what makes the paper's run tumble (wheels 2.1e4 rad/s);
#   kp = 7 s     proportional path, 3-stage low-pass at 0.55 rad/s. The slow pair of the averaged
#                loop is s^2 (s + d) + g (1 + kp s) with d = D_i/I_i = 0.2 1/s on every axis and
#                g = k (a.c)/4: it is damped only for kp > 1/d = 5 s (kp = 1, the previous value,
#                left it weakly unstable, +0.0056 +- 0.054i, and J oscillated at 1-3 % of J0 after
#                100 s);
#   leak = 0.045 1/s  damps the same pair further (Routh: (d + leak)(d leak + g kp) > g (1 + kp leak));
#                it does not move the optimum: the plant integrates the body rate itself;
#   k = 4, A x0.8, omega = 53 rad/s  (Table 1: 2.4, A, 36) chosen where the run lands low: with one
#                scalar estimate the averaged system has a 2-D set of equilibria around the optimum
#                (attitude errors the gradient along the one dither axis does not see), so where J
#                settles depends on the transient, not on stability alone. Found by a random search
#                of 300 sets (k 3-8, omega 50-100, A x0.7-1.5, kp 3-12, cutoff 0.5-2, leak 0.01-0.05,
#                e = 0; 6 met the target), then rounded.
# Averaged pair: -0.0219 +- 0.047i. Measured (escvs-sim, 300 s): J below 1 % of J0 from 62.8 s and
# never above it again, J = 5.4e-3 J0 at 100 s, 1.5e-3 at 300 s, wheels <= 248 rad/s; the same
# (below 1 % from 41-81 s to 300 s) with k or omega +-10 % or the inertia x0.7 .. x1.3. It does
# NOT survive delay or noise: 2 ms of delay or noise of 0.1 % of J0 and it tumbles (README).
# Reading of the six-entry C and A (see README "Readings"): the generalized input is
# u = [I^-1 tau_RW ; -I_RW^-1 tau_RW], so only three physical torques exist. Entries 1-3
# (body axes) drive the wheel torques tau_RW = diag(I) * u_1..3; entries 4-6 follow from the
# physics (u_4..6 = -(I/I_RW) u_1..3) and are computed but not published (axis "none").
# c4..c6 satisfy that relation exactly; a5/a2 = -40 and a6/a3 = -59.5 do not (-400, -600).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [3.3336e-5, 5.0e-5, 4.44e-5, -6.64e-3, -2.0e-3, -2.64e-3]   # Table 1 x 0.8
    k: 4.0                                   # Table 1: 2.4
    omega: 53.0                              # [rad/s] (Table 1: 36)
    e: 0.0                                   # [1/s] filter off (Table 1: 15)
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    # B for entries 1-3 is diag(I) [kg m^2]; for entries 4-6 (not published) -I_RW, so that the
    # controller's ~/state shows the wheel torque each of them would command.
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    # robust options (off in config/satellite.yaml)
    kp: 7.0                                  # proportional path gain [s] (> 1/d = 5 s)
    lpf_stages: 3
    lpf_cutoff: 0.55                         # [rad/s]
    leak: 0.045                              # [1/s]

satellite_sim:
  ros__parameters:
    inertia: [1.0, 2.0, 3.0]                 # Ixx, Iyy, Izz [kg m^2]
    wheel_inertia: [0.005, 0.005, 0.005]     # I_RW [kg m^2]
    damping: [0.2, 0.4, 0.6]                 # d1, d2, d3 [N m s/rad]
    q0: [0.57, 0.57, 0.57, 0.159]            # Q(0), scalar last (normalised)
    q_desired: [0.0, 0.0, 0.0, 1.0]          # Qd
    omega0: [0.01, 0.01, 0.01]               # W(0) [rad/s]
    wheel_speed0: [0.0, 0.0, 0.0]            # W_RW(0) [rad/s]
    dt: 0.001
    duration_s: 200.0
