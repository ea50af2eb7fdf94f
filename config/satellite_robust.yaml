# Config kind: certified over a region (config/regions/satellite.yaml; docs/verify/satellite_robust.md).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 150 s to 300 s.
# Satellite attitude ESC-VS with three reaction wheels, ROBUST law CERTIFIED OVER A REGION of initial
# states (issue 17): the paper's Table 1 plant values (as in config/satellite.yaml), the channels law
# (one estimate and one dither frequency per wheel, as in config/satellite_channels.yaml) with the
# high-pass filter, a leak and the gain schedule on J. The previous single-estimate set of this file
# (kp = 7 s, leak 0.045; its figures in docs/studies/) is docs/tuning/satellite_robust_kp7.yaml.
# Region (config/regions/satellite.yaml): attitude uniform over all rotations, body rates up to
# 0.05 rad/s, +-30 % inertia, wheel inertia and damping, delay 0-20 ms, noise std up to 0.1 % of J0;
# pass = J below 1 % of J0 within 300 s and from then to the end, wheels <= 600 rad/s throughout.
#   escvs-verify config/satellite_robust.yaml --region config/regions/satellite.yaml --count 200 \
#     --jobs 1 --out DIR
#   measured (seed 0 of the region file, 200 runs, 654 s wall at load average ~10):
#   199/200 passed (99.5 %), 95 % Wilson [97.2 %, 99.9 %] (Clopper-Pearson [97.2 %, 100.0 %]): target
#   95 % met; verdicts: pass 199, wheel_limit 1 (a 146 deg start, wheels 734 rad/s; it settles at
#   51 s); none non-finite. t_settle p50/p95/max 42.8/126/273 s; wheel peak p50/p95 324/497 rad/s;
#   by start angle: >= 135 deg 84/85, below 135 deg 115/115. Report: docs/verify/satellite_robust.md,
#   basin: docs/figures/satellite_robust_basin.png. From the paper's start (this file alone, escvs-sim
#   config/satellite_robust.yaml --out DIR, 300 s): J below 1 % of J0 at 110.9 s, J_tail_mean/J0 1.5e-5.
# Why these values (a reading of the tuned set, not a separate measurement):
#   gain_ref = 0.0246, gain_power = 0.707  k_eff = k (1 + J/gain_ref)^-0.707: the full k = 10.7 near
#                the optimum, k/14 at J = 1 (a 180 deg start). Far away the demodulated signal, and
#                with it uhat's ripple, grows with J; the schedule keeps the far-field descent slow and
#                direct, which is what keeps the wheels low: every radian the body turns costs
#                D_i/I_RW of wheel speed (the damping's momentum goes into the wheels), so a wandering
#                slew spends the 600 rad/s budget before it settles;
#   leak = 5.65 1/s, e = 3.23 1/s  uhat follows the demodulated gradient within ~0.2 s (a rate-like
#                command, no slow integrator to overshoot with);
#   k, omega, lpf_cutoff and A (x4.13 of docs/tuning/satellite_channels_paper/best.yaml's A): tuned.
# Limits (issue 17 item 4; on in the tuning and in the verification):
#   uhat_limit = 3       C_i * 3 = 10.1, 10.3, 6.9 rad/s^2 of body acceleration per axis, 5x the largest
#                        |uhat| of the 200 verified runs (0.599: with the fast leak uhat follows k_eff J,
#                        which the schedule keeps below k/14 = 0.77 for J <= 1); it stops a runaway only;
#   command_limit [12, 24, 24] N m per wheel (entries 4-6: the same wheel torques) = the body inertia
#                        times the accelerations uhat_limit allows (I_i C_i 3 = 10.1, 20.5, 20.7 N m)
#                        plus margin. The z dither alone is I_z A_z omega = 15.6 N m; the largest
#                        command of the 200 verified runs is 23.7 N m, so the limits do not bind there.
# Faults in real time (issue 23; bench/fault_matrix.py --after 60, busy loop, the far start): on the
#   default scheduler the transient plant stalls of 0.5-2 s recovered 4 times in 9. With every node on
#   SCHED_FIFO (escvs-run --sched-priority 20), resume_phase last_j and a 5 ms actuator timeout
#   (bench/satellite_start_far_lastj.yaml; none of the three is a default), 5 runs per cell:
#   controller stalls, plant stalls and J dropouts of 0.2-2 s recovered below 1 % of J0 within 60 s,
#   60/60 in the transient (10 s, slowest 48.0 s) and 60/60 after convergence (70 s, slowest 24.3 s);
#   none diverged, commands <= 23.6 N m (docs/faults.md).
# Tuned with escvs-tune in three seeded stages, each from the previous stage's best trial, on 12
# region draws of 300 s (docs/tuning/satellite_robust_region/scenarios.yaml: this region, seed 5;
# uniform rotations put about half the draws above 135 deg), objective settle (worst case of the 12),
# wheels <= 600 rad/s as a constraint, the limits on; stage 3's trial 13 (worst t_settle 92.9 s,
# wheels <= 481 rad/s on the batch). Commands and stage results: docs/tuning/satellite_robust_region/README.md;
# the last stage:
#   escvs-tune docs/tuning/satellite_robust_region/start3.yaml --space docs/tuning/satellite_robust_region/space3.yaml \
#     --scenarios docs/tuning/satellite_robust_region/scenarios.yaml --objective settle --quantile 1.0 \
#     --max-wheel-speed 600 --duration 300 --jobs 1 --trials 200 --timeout 840 --seed 19 --no-progress --out DIR
# Reading of the six-entry C and A: as in docs/tuning/satellite_robust_kp7.yaml (entries 4-6 follow
# from the physics, u_4..6 = -(I/I_RW) u_1..3, and are computed but not published).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [0.13734679788837317, 0.20600371653523694, 0.1829313002832904, -27.35729355587947,
      -8.240148661409478, -10.876996233060511]
    k: 10.693753645240816
    omega: 28.484262100658658                # [rad/s] channel 0 (channels 1, 2: x1.21, x1.4641)
    e: 3.2320227537622914                    # [1/s] high-pass filter
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2, 0, 1, 2]
    channel_ratios: [1.0, 1.21, 1.4641]
    kp: 0.0
    lpf_cutoff: 1.4456387794835313           # [rad/s]
    lpf_stages: 3
    leak: 5.64839926716079                   # [1/s]
    gain_ref: 0.02458959327548841            # [unit of J] gain schedule on J
    gain_power: 0.7071475920235588
    uhat_limit: 3.0
    command_limit: [12.0, 24.0, 24.0, 12.0, 24.0, 24.0]   # [N m]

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
    duration_s: 300.0
