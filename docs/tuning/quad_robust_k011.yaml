# Previous certified set of config/quad_robust.yaml, replaced on 2026-12-20 (172/200 on the region; the
# new set passes 179/200 and none diverges). Kept for comparison; its header below is as it was.
# Config kind: certified over a region (config/regions/quad.yaml; docs/verify/quad_robust.md).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 8 s to 60 s.
# Quadcopter attitude ESC-VS, ROBUST law, certified over a region (issue 17): the paper's plant
# (Table 2, as in config/quad.yaml) with the channels law (one estimate and dither per axis,
# omega_g = omega [1, 1.18, 1.73]), Scheinker's bounded update (bounded_ref = J_s), the proportional
# path (kp, 3 low-pass stages) and a leak; e = 0. Started from docs/tuning/quad_channels_paper/best.yaml
# (3.5 % of this region; with bounded_ref 0.05 alone 4/24 on a first short verify).
# Region: config/regions/quad.yaml: yaw and roll uniform in +-150 deg, pitch +-75 deg, body rates up to
# 0.5 rad/s, +-30 % inertia and k_r, delay 0-20 ms, noise std up to 0.1 % of J0; pass = J below 1 %
# of J0 within 5 s and staying below to 60 s; target 95 % of runs.
# Verified (offline, compiled simulator, the region's seed 0, 40 s wall on a shared 2-core machine):
#   escvs-verify config/quad_robust.yaml --region config/regions/quad.yaml --count 200 --jobs 1 --out DIR
#   172/200 passed (86.0 %), 95 % Wilson [80.5 %, 90.1 %] (Clopper-Pearson [80.4 %, 90.5 %]):
#   target NOT met; verdicts: pass 172, not_settled 21 (18 settled at 5.0-8.5 s, 3 at 15.6-33.2 s),
#   diverged 6, plant_error 1 (the Euler singularity); none non-finite. Report docs/verify/quad_robust.md,
#   basin map docs/figures/quad_robust_basin.png. The previous values of this file (k 0.191, kp 5.48,
#   omega 47.9) passed 159/200 = 79.5 % [73.4 %, 84.5 %] on the same draws.
# Lost runs: the diverged and plant-error runs have a mean delay of 17.0 ms against 9.7 ms for the
#   passed runs. The delay turns channel g's demodulated gradient by omega_g D (an inference): at
#   20 ms the yaw channel (85 rad/s) has cos(omega_g D) < 0, i.e. no descent. Neither the delayed
#   carrier (delay_comp_s 0.005-0.01), one demod_phase (+-0.3), lower ratios [1, 1.18, 1.4] nor
#   another omega (x0.8, x1.2, A omega kept) helped on a 100-draw screen (seed 3): see the report.
#   A diverged run: the body turns over and keeps turning; the unwrapped J = |euler|^2 counts
#   every turn as error (an attitude J cannot unwind). (First-order averaged system, previous set:
#   197/200 pass, the losses lie in the torque saturation and the delay, which it lacks.)
# Tuned (the region's distributions, 12 draws on seed 1, other than the verification's), twice:
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region_space.yaml \
#     --scenarios docs/tuning/quad_region12_scenarios.yaml --objective settle --quantile 0.9 \
#     --max-tail 0.01 --duration 60 --timeout 900 --trials 600 --jobs 1 --seed 17
#   (the base: quad_channels_paper/best.yaml + bounded_ref 0.05 + the limits below; 135 trials;
#   that set passed 79.5 %), then from it over a narrow space (k 0.1-0.4, bounded_ref 0.06-0.3,
#   omega 38-62, A x0.75-1.4, kp 3-10, lpf_cutoff 15-40, leak 0.1-0.45) with --seed 23
#   --timeout 400 --prune-factor 1000: 131 trials; trial 79 (settle q0.9 2.83 s, worst t_1pct 3.03 s,
#   12/12 converged) chosen on the 100-draw seed-3 screen (87 against the previous set's 84).
# Safe by default (issue 17 item 4): uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis, 4x the largest
#   uhat of the 200 runs, 0.22) and command_limit 1 N m per axis: about a 0.25 m arm x 4 N of
#   differential thrust on this 0.0075 kg m^2 airframe (133 rad/s^2 in roll and pitch). A real yaw
#   actuator (rotor drag torque) is usually weaker; tune again with its own rating. The tuned dither
#   uses the torque bound (peak command 1 N m), so the set is tuned and verified WITH the limits on.
# The previous robust set (kp = 10 s, 3 stages at 0.7 rad/s), whose figures docs/studies/robust.md
# and docs/studies/tuning.md report, is kept as docs/tuning/quad_robust_kp10.yaml.
# One params file for every tool: `ros2 run escvs_ros controller --ros-args --params-file config/quad_robust.yaml`,
# the plant simulator node, escvs-run and the offline escvs-sim all read their own section.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.988955737647986, 1.4834261893410325, 0.9699382139006341]
    k: 0.11131694857422171
    omega: 49.201990791602434
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 8.627277662027536
    lpf_cutoff: 29.898930309923763
    lpf_stages: 3
    leak: 0.1800995764930526
    bounded_ref: 0.13841570732566205
    uhat_limit: 1.0
    command_limit: [1.0, 1.0, 1.0]
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
