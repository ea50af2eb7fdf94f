# Config kind: converging from the paper's start (not verified over a region).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 70 s to 200 s.
# Satellite attitude ESC-VS with three reaction wheels, CHANNELS law: one estimate and one dither
# frequency per wheel (body axis), the paper's Table 1 plant values (exactly as in
# config/satellite.yaml). With the single estimate uhat the averaged system has a 2-D set of
# equilibria around the optimum (grad J . A = 0) and where J settles depends on the transient
# (docs/studies/tuning.md "Satellite: what limits the worst case"); with one estimate per axis each channel follows
# its own gradient, uhat_g' = -(k/2) grad J . A_g, and the optimal attitude is an isolated
# equilibrium (only the wheel speeds stay free: 3 zero eigenvalues of the averaged system, not 5).
#   channels [0, 1, 2, 0, 1, 2]  entry i (body axis) and entry i+3 (wheel i) come from the same
#                wheel torque, so they share channel i;
#   channel_ratios [1, 1.21, 1.4641]  omega_g = omega * r_g: 55.7, 67.4, 81.6 rad/s (distinct, no
#                ratio twice another or the sum of two others; 2 r_1 is 1.8 % from r_0 + r_2: a
#                beat at 0.044 omega = 2.5 rad/s, 35 times faster than the slowest averaged pole,
#                0.07 1/s, so it averages out here; docs/tuning/quad_channels.yaml uses ratios farther
#                from every resonance);
#   e, leak      high-pass filter and leak of the tuned single-estimate set
#                (docs/tuning/satellite_hpf/best.yaml); k x0.607, omega x1.58 and A x3.52 of that
#                set, found by a random search of 26 sets over its 8-run default tuning batch.
# Limits (safe by default, issue 17 item 4): uhat_limit = 3 (C_i * 3 = 10.1, 10.3, 6.9 rad/s^2 of body
# acceleration; the nominal run's |uhat| peaks at 0.32) and command_limit [12, 24, 24] N m per wheel
# (entries 4-6: the same torques) = the body inertia times those accelerations plus margin, as in
# config/satellite_robust.yaml; they do not bind in the nominal run (the same run with and without).
# The tuned set of this law is docs/tuning/satellite_channels/best.yaml (docs/howto/tune.md "Tuning").
# Reading of the six-entry C and A: as in config/satellite_robust.yaml (entries 4-6 follow from
# the physics, u_4..6 = -(I/I_RW) u_1..3, and are computed but not published).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [6.1946e-3, 9.2912e-3, 8.2506e-3, -1.23387, -0.371647, -0.490574]
    k: 0.34247                               # learning gain
    omega: 55.74                             # [rad/s] channel 0's dither frequency
    e: 3.3974                                # [1/s] high-pass filter
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    leak: 0.23065                            # [1/s]
    channels: [0, 1, 2, 0, 1, 2]
    channel_ratios: [1.0, 1.21, 1.4641]
    # limits (issue 17 item 4), the same wheels as config/satellite_robust.yaml: see the header
    uhat_limit: 3.0
    command_limit: [12.0, 24.0, 24.0, 12.0, 24.0, 24.0]   # [N m]

satellite_sim:
  ros__parameters:
    inertia: [1.0, 2.0, 3.0]                 # Ixx, Iyy, Izz [kg m^2]
    wheel_inertia: [0.005, 0.005, 0.005]     # I_RW [kg m^2]
    damping: [0.2, 0.4, 0.6]                 # D [N m s/rad]
    q0: [0.57, 0.57, 0.57, 0.159]            # initial attitude (scalar last; normalised)
    q_desired: [0.0, 0.0, 0.0, 1.0]          # desired attitude
    omega0: [0.01, 0.01, 0.01]               # initial body rate [rad/s]
    wheel_speed0: [0.0, 0.0, 0.0]            # initial wheel speeds [rad/s]
    dt: 0.001                                # RK4 step [s]
    duration_s: 200.0                        # default run length [s]
