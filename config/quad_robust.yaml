# Config kind: certified over a region (config/regions/quad.yaml; docs/verify/quad_robust.md).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 11 s to 60 s.
# Quadcopter attitude ESC-VS, ROBUST law, certified over a region (issue 17): the paper's plant
# (Table 2, as in config/quad.yaml) with the channels law (one estimate and dither per axis,
# omega_g = omega [1, 1.18, 1.73]), Scheinker's bounded update (bounded_ref = J_s) with its phase
# rate limited to 0.6 omega_g (bounded_rate), the proportional path (kp, 3 low-pass stages), a leak
# and the delayed demodulation carrier (delay_comp_s 5.3 ms, about the region's mean delay;
# delay_comp_hessian 0); e = 0.
# Region: config/regions/quad.yaml: yaw and roll uniform in +-150 deg, pitch +-75 deg, body rates up to
# 0.5 rad/s, +-30 % inertia and k_r, delay 0-20 ms, noise std up to 0.1 % of J0; pass = J below 1 %
# of J0 within 5 s and staying below to 60 s; target 95 % of runs.
# Verified (offline, compiled simulator, the region's seed 0, 25 s wall with 2 jobs):
#   escvs-verify config/quad_robust.yaml --region config/regions/quad.yaml --count 200 --jobs 2 --out DIR
#   196/200 passed (98.0 %), 95 % Wilson [95.0 %, 99.2 %] (Clopper-Pearson [95.0 %, 99.5 %]):
#   target met. Verdicts: pass 196, not_settled 4 (three settle by 5.05-5.9 s, draw 186 at pitch
#   74.5 deg by 19.8 s); none diverged, none non-finite. t_settle p50 2.9 s, p95 4.4 s. Other seeds
#   (--seed S): 3: 199/200, 11: 198/200, 21 (held out, never looked at before this set): 193/200;
#   pooled 786/800 (98.3 %, Wilson [97.1 %, 99.0 %]). The same gains without the rate limit
#   (bounded_rate 0, the previous set): 179 (seed 0), 95 of seed 3's first 100, 178 (11), 175 (21).
#   Report docs/verify/quad_robust.md, basin map docs/figures/quad_robust_basin.png.
# Why the rate limit (docs/concepts/options.md, "The bounded update's phase rate"): far from the
#   optimum |J'| / J_s reaches omega (190 rad/s against 47 on draw 124), the dither's phase omega t - psi
#   stands still and A omega cos(.) is a held push: every failed draw of the previous set first
#   tumbled this way. rho = 0.6 was picked on seed 0 among 0.3..0.7 (179, 188, 194, 196, 192 passed);
#   seeds 3, 11 and 21 confirm it. Its cost: where the dither alone makes |J'| / J_s exceed rho omega
#   (near the chart's pitch limit, where Euler rates grow as 1/cos(theta)) the limit acts on every
#   period and the descent waits: seed 21's draw 20 (pitch 72 deg) stays near J0 for 50 s (4.5 s
#   without the limit). Slow, not lost.
# Real time over DDS (escvs-verify --ros --count 40, the first 40 draws of seed 0, one busy loop on the
#   2-core machine, 2561 s): 40/40 passed (Wilson [91.2 %, 100.0 %]): target met in real time. None
#   diverged; t_settle median 2.97 s, max 4.83 s, within -0.51..+0.68 s of the same draws offline
#   (median +0.04 s); 2 runs above 1.5 J0 (peak 2.35 J0); commands <= 1 N m. Before escvs-run's probe
#   read the states in batches (it cost the loaded run 17 % of a core, the run 117 % of the one core
#   left): 17/20 on the first 20; before the injectors loaded their kernels at start-up: 10/20; the
#   previous set (no rate limit) 10/20 with 6 tumbles up to 10.8 J0 (docs/verify/quad_robust.md).
#   Before j_timeout_s 2.5 (below): 0/20.
# From a small start (this file's: J0 = 0.14) the dither ripple, an absolute floor of J of about
#   1e-3, is close to 1 % of J0: below it from 11 s on.
# Tuned (without the rate limit; the region's distributions, 40 draws on seed 1, other than the
#   verification's), from the previous set, over docs/tuning/quad_robust_region3_space.yaml (delay_comp_s added):
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region3_space.yaml \
#     --scenarios docs/tuning/quad_region40_scenarios.yaml --objective settle --quantile 0.95 \
#     --duration 60 --prune-factor 1e6 --timeout 2400 --trials 400 --jobs 1 --seed 31
#   (186 trials in 2412 s). The 7 best trials (settle q0.95 4.13-4.58 s on the 40 draws) were screened
#   on 100 draws of seed 3 (docs/tuning/quad_region_screen.yaml): 85-95 passed; trial 88 (95/100, none
#   diverged; settle q0.95 4.50 s on the batch) is this set's gains; bounded_rate 0.6 was added to it
#   untuned otherwise (above).
# Safe by default (issue 17 item 4): uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis, 4x the largest
#   uhat of the 200 runs, 0.25) and command_limit 1 N m per axis: about a 0.25 m arm x 4 N of
#   differential thrust on this 0.0075 kg m^2 airframe (133 rad/s^2 in roll and pitch). A real yaw
#   actuator (rotor drag torque) is usually weaker; tune again with its own rating. The tuned dither
#   uses the torque bound (peak command 1 N m), so the set is tuned and verified WITH the limits on.
# J timeout (issue 23): j_timeout_s 2.5 s, not the default 0.5 s. A J dropout shorter than that is
#   ridden through on the last good J (the dither goes on, uhat is not driven) instead of cutting the
#   dither to the safe output and resuming it. Offline over the region (escvs-verify with a
#   fault_injector episode; the 200 draws above): dropouts of 0.5, 1 and 2 s at 10 s: 196, 196, 196 of
#   200 passed (the fault-free 196). Measured on the gains without the rate limit (fault-free 179):
#   with j_timeout_s 0.5 s: 179, 135, 134 (the cut and the resume push small-J0 runs above 1 % of J0
#   for 1-3 s); other resume settings at 1 s: decay 127, hold_estimate 122, reseed 5, resume_rephase
#   false 0. A longer dropout still ends in the zero output (docs/faults.md).
# Faults in real time (issue 23; bench/fault_matrix.py, 5 runs per cell, busy loop, far start):
#   stalls of the controller or the plant and J dropouts of 0.2-2 s: after convergence 60/60
#   recovered, in the transient 60/60 (re-measured 2026-12-25 after the injector warm-up and the
#   probe's batches: slowest 3.9 s, peak 1.05 J0; 59/60 before), none diverged (docs/faults.md).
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
    bounded_rate: 0.6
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
