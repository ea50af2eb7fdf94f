# A quadcopter set that meets issue 17's OFFLINE region target but not real time under load: kept
# beside config/quad_robust.yaml, not instead of it (docs/verify/quad_robust.md, "Trial 58").
# The paper's plant with the channels law (yaw on the base dither frequency, pitch 1.18 and roll
# 1.73 omega: channels [2, 1, 0], so every axis's dither stays inside its 1 N m bound), the bounded
# update, the proportional path, a leak and the delayed demodulation carrier, like
# config/quad_robust.yaml; tuned from it (trial 58 of docs/tuning/quad_robust_region4_space.yaml).
# Offline over config/regions/quad.yaml (pass: below 1 % of J0 by 5 s, staying to 60 s):
#   escvs-verify docs/tuning/quad_robust_t58.yaml --region config/regions/quad.yaml --count 200 --jobs 2 --out DIR
#   seed 0: 192/200 (96.0 %, Wilson [92.3 %, 98.0 %]), none diverged; seed 3: 96/100; seed 11:
#   191/200 with 2 draws above 10 J0 (config/quad_robust.yaml: 179, 95 and 178).
# Real time over DDS, one busy loop holding a core (escvs-verify --ros --count 20, the first 20
#   draws of seed 0, all 20 passing offline): 4/20 passed, 14 not settled, 2 diverged (J above
#   10 J0); 1357 s, load average 4.4 at the end.
#   config/quad_robust.yaml passes 10/20 there with none diverged. Its faster roll dither (93.8 rad/s
#   against 80.9) and higher gain leave less margin for the loaded chain's sampling jitter and gaps
#   (a reading, not isolated). After convergence it recovers from every stall and J dropout of
#   0.5-2 s in real time (27/27, docs/faults.md), not from every dropout in the transient (2/3).
# Limits as config/quad_robust.yaml's (uhat_limit 1, command_limit 1 N m; the largest uhat of the
#   200 runs 0.39); the dithers take 68 %, 70 % and 67 % of the bound on roll, pitch and yaw.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.9682689391436194, 1.4523961467346957, 0.9496492205424807]
    k: 0.06562115927866004
    omega: 54.21179254671795
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [2, 1, 0]
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 12.118891891182576
    lpf_cutoff: 14.298887448116034
    lpf_stages: 3
    leak: 0.15571432912617847
    bounded_ref: 0.4248445316395941
    delay_comp_s: 0.006101934110010475
    uhat_limit: 1.0
    command_limit: [1.0, 1.0, 1.0]
    j_timeout_s: 2.5
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
