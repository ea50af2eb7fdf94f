# Config kind: converging from the paper's start without delay (diverges with a 10 ms delay, see below).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 180 s to 200 s.
# Satellite, TUNED (not the paper's values): Table 1 with k x 10 (2.4 -> 24), A x 0.3 and the
# high-pass filter off (e = 0). It is the converging set with the lowest J_tail_mean in the grid of
# the paper's tuning guidelines (scripts/reproduce_paper.py; docs/studies/reproduction.md "Reproduction"): over 200 s it
# ends with J_tail_mean = 0.8 % of J0 and J_tail_max = 1 % of J0, wheels below 1800 rad/s.
# Its transient is poor: uhat peaks at 24 (body torques up to ~80 N m) and J first falls below
# 10 % of J0 only after ~91 s. Everything else as in config/satellite.yaml.
# Limits (safe by default, issue 17 item 4): this set needs large torques, so they are sized to it:
# uhat_limit = 30 (the nominal run's |uhat| peaks at 24.4) and command_limit [105, 210, 210] N m per
# wheel = the body inertia times the accelerations C_i * 30 (101, 205, 207 N m) plus margin; they do
# not bind in the nominal run. With a 10 ms delay (escvs-sim ... --delay 0.01) the set diverges:
# without limits the state went non-finite at 43.6 s (wheels ~7e5 rad/s); with them it still diverges and goes
# non-finite later, at 108.6 s: a bounded torque (<= 210 N m on 0.005 kg m^2) still spins the wheels
# up without bound (to ~6.5e5 rad/s) until the integration fails. Limits small enough to keep that
# run finite (config/satellite_robust.yaml's: uhat 3, 12/24/24 N m; wheels <= 214 rad/s) stop this
# set from converging at all (J stays at J0 in the nominal run), so they are not used here.
# Reading of the six-entry C and A (see docs/studies/reproduction.md "Readings"): the generalized input is
# u = [I^-1 tau_RW ; -I_RW^-1 tau_RW], so only three physical torques exist. Entries 1-3
# (body axes) drive the wheel torques tau_RW = diag(I) * u_1..3; entries 4-6 follow from the
# physics (u_4..6 = -(I/I_RW) u_1..3) and are computed but not published (axis "none").
# c4..c6 satisfy that relation exactly; a5/a2 = -40 and a6/a3 = -59.5 do not (-400, -600).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [1.2501e-5, 1.875e-5, 1.665e-5, -2.49e-3, -7.5e-4, -9.9e-4]   # 0.3 x Table 1
    k: 24.0                                  # 10 x Table 1
    omega: 36.0                              # [rad/s]
    e: 0.0                                   # filter off (Table 1: 15)
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    # B for entries 1-3 is diag(I) [kg m^2]; for entries 4-6 (not published) -I_RW, so that the
    # controller's ~/state shows the wheel torque each of them would command.
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    # limits (issue 17 item 4): see the header
    uhat_limit: 30.0
    command_limit: [105.0, 210.0, 210.0, 105.0, 210.0, 210.0]   # [N m]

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
