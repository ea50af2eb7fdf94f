# Config kind: paper reproduction (Table 1, kept exactly).
# Satellite attitude ESC-VS with three reaction wheels: the paper's Table 1, values exactly as printed.
# Reading of the six-entry C and A (see docs/studies/reproduction.md "Readings"): the generalized input is
# u = [I^-1 tau_RW ; -I_RW^-1 tau_RW], so only three physical torques exist. Entries 1-3
# (body axes) drive the wheel torques tau_RW = diag(I) * u_1..3; entries 4-6 follow from the
# physics (u_4..6 = -(I/I_RW) u_1..3) and are computed but not published (axis "none").
# c4..c6 satisfy that relation exactly; a5/a2 = -40 and a6/a3 = -59.5 do not (-400, -600).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [4.167e-5, 6.25e-5, 5.55e-5, -8.3e-3, -2.5e-3, -3.3e-3]
    k: 2.4
    omega: 36.0                              # [rad/s]
    e: 15.0                                  # [1/s]
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    # B for entries 1-3 is diag(I) [kg m^2]; for entries 4-6 (not published) -I_RW, so that the
    # controller's ~/state shows the wheel torque each of them would command.
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link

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
