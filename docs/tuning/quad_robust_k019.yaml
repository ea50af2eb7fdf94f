# KEPT: the previous values of config/quad_robust.yaml (first region tuning), replaced by a second
# short tuning (172/200 against 159/200 on the region's seed 0). The figures below are this set's.
# Quadcopter attitude ESC-VS, ROBUST law, certified over a region (issue 17): the paper's plant
# (Table 2, as in config/quad.yaml) with the channels law (one estimate and dither per axis,
# omega_g = omega [1, 1.18, 1.73]), Scheinker's bounded update (bounded_ref = J_s), the proportional
# path (kp, 3 low-pass stages) and a leak; e = 0. Started from docs/tuning/quad_channels_paper/best.yaml
# (3.5 % of this region; with bounded_ref 0.05 alone 4/24 on a first short verify).
# Region: config/regions/quad.yaml: yaw and roll uniform in +-150 deg, pitch +-75 deg, body rates up to
# 0.5 rad/s, +-30 % inertia and k_r, delay 0-20 ms, noise std up to 0.1 % of J0; pass = J below 1 %
# of J0 within 5 s and staying below to 60 s; target 95 % of runs.
# Verified (offline, compiled simulator, the region's seed 0, 190 s wall on a shared 2-core machine):
#   escvs-verify config/quad_robust.yaml --region config/regions/quad.yaml --count 200 --jobs 1 --out DIR
#   159/200 passed (79.5 %), 95 % Wilson [73.4 %, 84.5 %] (Clopper-Pearson [73.2 %, 84.9 %]):
#   target NOT met; verdicts: pass 159, not_settled 32 (settled at 5.1-25.6 s), diverged 8, plant_error 1
#   (the Euler singularity at 0.35 s); none non-finite. Report docs/verify/quad_robust.md, basin map
#   docs/figures/quad_robust_basin.png.
# Averaged system (escvs_ros/offline/averaging.py simulate_averaged, the same 200 draws, 60 s): 197
#   pass, so 40 of the 41 failures are NOT in the first-order average (it settles them in 0.7-4.2 s):
#   what loses them lies beyond it: the torque saturation (every one of the 200 runs reaches
#   command_limit; the average knows no limit) and the measurement delay (the 8 diverged runs and
#   the plant error: mean delay 15 ms against 9.7 ms for the passed runs; the average has no delay).
#   The delay turns channel g's demodulated gradient by omega_g D (an inference): at 20 ms the yaw
#   channel (82.9 rad/s) has cos(omega_g D) = -0.09, i.e. no descent.
#   A diverged run ends with |euler| = 19-60 rad: the body turns over and keeps turning, and the
#   unwrapped J = |euler|^2 counts every turn as error (an attitude J cannot unwind).
# Tuned (the region's distributions, 12 draws on seed 1, other than the verification's):
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region_space.yaml \
#     --scenarios docs/tuning/quad_region12_scenarios.yaml --objective settle --quantile 0.9 \
#     --max-tail 0.01 --duration 60 --timeout 900 --trials 600 --jobs 1 --seed 17
#   (the base: quad_channels_paper/best.yaml + bounded_ref 0.05 + the limits below; stopped after 135
#   trials, 14 min; best trial 120, settle quantile 0.9 = 2.79 s, worst t_1pct 6.82 s, 12/12 converged.
#   A second study from this set on 24 draws (seed 2) was stopped after 3 trials: with the default
#   prune factor one diverging draw prunes every trial, and without pruning a trial took 1 min.)
# Safe by default (issue 17 item 4): uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis, 3x the largest
#   uhat of the 200 runs, 0.31) and command_limit 1 N m per axis: about a 0.25 m arm x 4 N of
#   differential thrust on this 0.0075 kg m^2 airframe (133 rad/s^2 in roll and pitch). A real yaw
#   actuator (rotor drag torque) is usually weaker; tune again with its own rating. The tuned dither
#   uses the torque bound (peak command 1 N m), so the set is tuned and verified WITH the limits on.
# The previous robust set (kp = 10 s, 3 stages at 0.7 rad/s), whose figures the README's "Robust
# law" and "Tuning" sections report, is kept as docs/tuning/quad_robust_kp10.yaml.
# One params file for every tool: `ros2 run escvs_ros controller --ros-args --params-file config/quad_robust.yaml`,
# the plant simulator node, escvs-run and the offline escvs-sim all read their own section.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.9142645219451767, 1.3713899259681355, 0.8966833030942652]
    k: 0.19108439118307116
    omega: 47.91695450857654
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 5.476098834145406
    lpf_cutoff: 26.35893270326291
    lpf_stages: 3
    leak: 0.21010058281364138
    bounded_ref: 0.1313184344964602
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
