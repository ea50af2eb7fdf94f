# Config kind: certified over a region (config/regions/unicycle.yaml; docs/verify/unicycle_robust.md).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J below 1 % of J0 from 100 s to 300 s.
# Acceleration-controlled unicycle, source seeking, ROBUST law ("spin" mode), certified over a
# region of initial states (issue 17). Plant: the paper's Table 3 values (exactly as in
# config/unicycle.yaml). Design after Zhang, Arnold, Ghods, Siranosian & Krstic (2007): keep the
# vehicle turning at a constant rate Omega and seek on the forward channel only.
#   angular axis: C = A = 0 and bias = d_omega * Omega = 0.1 * 2.0 = 0.2 rad/s^2, which holds
#                 the turn at Omega = 2 rad/s;
#   linear axis:  ESC-VS with demodulation phase pi (the lag of uhat and v reversed; averaged,
#                 p' = -(k a c / (4 Omega^2)) grad J with a leak-free integrator).
#
# Region: config/regions/unicycle.yaml (start 0.5-10 m from the target, any heading, |v0| <= 0.5
# m/s, +-30 % d_v and d_omega, delay 0-20 ms, noise std up to 0.1 % of each run's J0; pass =
# within 0.1 m, J < 0.01 m^2, by 300 s and staying there). Verified with
#   escvs-verify config/unicycle_robust.yaml --region config/regions/unicycle.yaml --count 200 --jobs 1 --out DIR
# (seed 0, the region file's): 200/200 passed (100 %), 95 % Wilson [98.1 %, 100 %],
# Clopper-Pearson [98.2 %, 100 %]; from beyond 5 m 150/150; no non-finite run, no plant error;
# settling time median 136 s, p95 258 s, max 295 s (the margin to 300 s is thin for the farthest
# starts). Report: docs/verify/unicycle_robust.md, basin: docs/figures/unicycle_robust_basin.png.
#
# What changed from the previous set (docs/tuning/unicycle_robust_spin_paper_gains.yaml: the
# paper's k = 12.5, A = 5.2e-3, omega = 50; 0 % of this region, 169 non-finite runs, 31 plant
# errors) and why (found by hand, escvs-verify on 16 region draws per candidate, then the 200):
#   * the noise is what broke the old set: its std is 0.1 % of J0, i.e. up to 0.1 m^2 for a 10 m
#     start, against a dither signal in J of |grad J| A / omega ~ 2e-5 m^2 at 0.1 m. The white
#     noise drives uhat by k omega sigma (a random walk), the descent by k A c: for the same
#     averaged rate, the noise's share scales as omega sigma / A. So A x100 (0.52) with
#     k / 50 (0.25) and omega / 2 (25 rad/s): the averaged rate k A c / (4 Omega^2) is x2 the
#     old one (it ends the far starts by 300 s), the noise's drive is /100;
#   * the ripple k J sin(omega t) of uhat, which diverged the far starts, is /50 with k;
#   * leak 0.5 1/s: a constant uhat only widens the turning circle (radius v / Omega), which the
#     demodulated gradient does not see, so without a leak the noise's random walk of uhat is
#     unchecked; 0.5 1/s costs ~14 deg of phase at Omega = 2 rad/s;
#   * omega = 25 rad/s also halves the phase the 20 ms delay costs (0.5 rad instead of 1).
#   Measured on the same 16 draws: A 0.52, omega 50, k 0.25, leak 0.5: 15/16; leak 0.2: 12/16;
#   k 0.35: 12/16; omega 25 with A 0.26: 12/16; omega 25, A 0.52, k 0.25, leak 0.5: 16/16.
#   Tuning check, with the initial states in the batch (16 draws of the region, seed 1):
#     escvs-tune config/unicycle_robust.yaml --out DIR \
#        --trials 80 --jobs 1 --space docs/tuning/unicycle_robust_space.yaml --scenarios REGION16 --objective settle --quantile 1.0 --timeout 840 --seed 17
#   (REGION16 = config/regions/unicycle.yaml with count 16, seed 1; runs of the config's 200 s;
#   57 trials in 840 s, exit 0).
#   Its objective is the time to stay below 1 % of J0, not the region's absolute 0.01 m^2: its
#   best (k 0.42, omega 20.3, A 0.884, leak 0.46; worst settle 37.6 s against this set's 109.6 s
#   on that batch) passes only 190/200 of the region with the verify command above (95 %,
#   Wilson [91.0 %, 97.3 %]; 10 starts beyond 7.5 m end on a noise floor of J ~ 0.01-0.016 m^2:
#   the larger k lets more of the noise through). So this hand-found set stays.
#
# Limits (issue 17 item 4). The model is a unit-mass point: force.x is the forward acceleration
# [m/s^2], torque.z the angular acceleration [rad/s^2]; the paper gives no actuator rating, so
# the limits are sized to the largest useful command of the region: force.x = C uhat +
# A omega cos(omega t), with the dither A omega = 13 m/s^2 and C k J0 = 2.4 * 0.25 * 100 = 60
# m/s^2 of ripple at the farthest start; the verification's peaks are |uhat| 34.2 and
# |command| 82.9 m/s^2. uhat_limit = 40 and command_limit force.x = 100 m/s^2 sit above those
# (they never act inside the region) and bound any run outside it; torque.z only carries the
# 0.2 rad/s^2 bias: 0.5 rad/s^2. A tighter variant (k 0.3, gain_ref 30, gain_power 0.5,
# uhat_limit 15, command_limit [0.5, 50], peak command 38 m/s^2) gave 199/200 (one start beyond
# 7.5 m did not settle by 300 s).
escvs_controller:
  ros__parameters:
    C: [0.0, 2.4]                            # angular channel not seeking (Table 3: c1 = 0.4)
    A: [0.0, 0.52]                           # x100 the paper's a2 = 5.2e-3 (the noise, above)
    k: 0.25                                  # the paper's 12.5 / 50
    omega: 25.0                              # [rad/s]
    e: 0.0                                   # no high-pass filter
    h0: 0.0
    uhat0: 0.0
    axes: [torque.z, force.x]
    input_scale: [1.0, 1.0]
    rate_hz: 1000.0
    frame_id: base_link
    # robust options (off in config/unicycle.yaml)
    bias: [0.2, 0.0]                         # holds the turn at Omega = 2 rad/s
    demod_phase: 3.141592653589793           # [rad]
    leak: 0.5                                # [1/s]
    uhat_limit: 40.0
    command_limit: [0.5, 100.0]              # [rad/s^2, m/s^2]

unicycle_sim:
  ros__parameters:
    d_v: 0.2                                 # [1/s]
    d_omega: 0.1                             # [1/s]
    position0: [2.0, 2.0]                    # x(0), y(0) [m]
    heading0: 0.0                            # not in the paper: this package's reading [rad]
    target: [1.0, 1.0]                       # x_d, y_d [m]
    v0: 0.0                                  # [m/s]
    omega0: 3.0                              # W(0) [rad/s]
    dt: 0.001
    duration_s: 200.0
