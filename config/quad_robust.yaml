# Config kind: certified over a region (config/regions/quad.yaml; docs/verify/quad_robust.md).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 11 s to 60 s.
# Quadcopter attitude ESC-VS, ROBUST law, certified over a region (issue 17): the paper's plant
# (Table 2, as in config/quad.yaml) with the channels law (one estimate and dither per axis,
# omega_g = omega [1, 1.18, 1.73]), Scheinker's bounded update (bounded_ref = J_s), the proportional
# path (kp, 3 low-pass stages), a leak and the delayed demodulation carrier (delay_comp_s 5.3 ms,
# about the region's mean delay; delay_comp_hessian 0); e = 0.
# Region: config/regions/quad.yaml: yaw and roll uniform in +-150 deg, pitch +-75 deg, body rates up to
# 0.5 rad/s, +-30 % inertia and k_r, delay 0-20 ms, noise std up to 0.1 % of J0; pass = J below 1 %
# of J0 within 5 s and staying below to 60 s; target 95 % of runs.
# Verified (offline, compiled simulator, the region's seed 0, 24 s wall with 2 jobs):
#   escvs-verify config/quad_robust.yaml --region config/regions/quad.yaml --count 200 --jobs 2 --out DIR
#   179/200 passed (89.5 %), 95 % Wilson [84.5 %, 93.0 %] (Clopper-Pearson [84.4 %, 93.4 %]):
#   target NOT met. Verdicts: pass 179, not_settled 21; none diverged, none reached the Euler
#   singularity, none non-finite (the previous set, docs/tuning/quad_robust_k011.yaml: 172/200 with 6
#   diverged and 1 plant error, all of them at the longer delays). Every run settles: t_settle p95
#   6.5 s, max 15.9 s. Report docs/verify/quad_robust.md, basin map docs/figures/quad_robust_basin.png.
# Real time over DDS (escvs-verify --ros, the first 20 draws, one busy loop on the 2-core machine):
#   10/20 passed (offline 19/20 on the same draws), none diverged; 8 of the 10 others settle by 5.1-7.1 s,
#   2 by 43-49 s after a late excursion. Before j_timeout_s 2.5 (below): 0/20, the starved chain's J
#   gaps of 0.5-2 s each cutting the dither (docs/verify/quad_robust.md).
# The 5 s deadline is what is missed: the failed draws are slow, not lost (see the report for the
#   averaged system's reading). From a small start (this file's: J0 = 0.14) the dither ripple, an
#   absolute floor of J of about 1e-3, is close to 1 % of J0: below it from 11 s on.
# Tuned (the region's distributions, 40 draws on seed 1, other than the verification's), from the
#   previous set, over docs/tuning/quad_robust_region3_space.yaml (delay_comp_s added):
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region3_space.yaml \
#     --scenarios docs/tuning/quad_region40_scenarios.yaml --objective settle --quantile 0.95 \
#     --duration 60 --prune-factor 1e6 --timeout 2400 --trials 400 --jobs 1 --seed 31
#   (186 trials in 2412 s). The 7 best trials (settle q0.95 4.13-4.58 s on the 40 draws) were screened
#   on 100 draws of seed 3 (docs/tuning/quad_region_screen.yaml): 85-95 passed; trial 88 (95/100, none
#   diverged; settle q0.95 4.50 s on the batch) is this set, certified once on seed 0 above.
# Safe by default (issue 17 item 4): uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis, 4x the largest
#   uhat of the 200 runs, 0.25) and command_limit 1 N m per axis: about a 0.25 m arm x 4 N of
#   differential thrust on this 0.0075 kg m^2 airframe (133 rad/s^2 in roll and pitch). A real yaw
#   actuator (rotor drag torque) is usually weaker; tune again with its own rating. The tuned dither
#   uses the torque bound (peak command 1 N m), so the set is tuned and verified WITH the limits on.
# J timeout (issue 23): j_timeout_s 2.5 s, not the default 0.5 s. A J dropout shorter than that is
#   ridden through on the last good J (the dither goes on, uhat is not driven) instead of cutting the
#   dither to the safe output and resuming it. Offline over the region (escvs-verify with a
#   fault_injector episode; the 200 draws above): dropouts of 0.5, 1 and 2 s at 10 s: 179, 179, 179 of
#   200 passed (the fault-free 179); with 0.5 s: 179, 135, 134 (the cut and the resume push small-J0
#   runs above 1 % of J0 for 1-3 s). Other resume settings at 1 s: decay 127, hold_estimate 122, reseed
#   5, resume_rephase false 0. A longer dropout still ends in the zero output (docs/faults.md).
# Earlier sets: docs/tuning/quad_robust_k011.yaml (172/200), docs/tuning/quad_robust_k019.yaml
#   (159/200), docs/tuning/quad_robust_kp10.yaml (the figures of docs/studies/robust.md and tuning.md).
# One params file for every tool: `ros2 run escvs_ros controller --ros-args --params-file config/quad_robust.yaml`,
# the plant simulator node, escvs-run and the offline escvs-sim all read their own section.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [1.0752495298818854, 1.6128662304916759, 1.0545725848069822]
    k: 0.05509500567932438
    omega: 46.77962280768162
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 10.237836721964108
    lpf_cutoff: 16.76314929267672
    lpf_stages: 3
    leak: 0.205765869333564
    bounded_ref: 0.2706106124241019
    delay_comp_s: 0.005276326779384167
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
