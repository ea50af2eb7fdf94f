# Moved here from config/quad_robust.yaml (issue 17): the previous robust set (kp = 10 s, 3 stages at
# 0.7 rad/s), whose figures the README's "Robust law" and "Tuning" sections report; config/quad_robust.yaml
# is now the set certified over config/regions/quad.yaml. Paths below that say config/quad_robust.yaml
# meant this file. Quadcopter attitude ESC-VS, ROBUST law: the paper's Table 2 (plant and law values exactly as in
# config/quad.yaml) plus the proportional path of escvs_ros/core/law/:
#   u = C*(uhat + kp*z) + A*omega*cos(omega t),  z = 3-stage low-pass (0.7 rad/s) of uhat's rate.
# Why: the paper's averaged loop s^2 (s + d) + k a c has no s term (a marginal pair of poles);
# kp supplies it (kp * k a c * s). The low-pass keeps the dither ripple (amplitude ~ k J omega at
# omega) out of that path: each stage passes about wl/omega of it, so one stage leaves a ripple
# of ~ k J wl in z (measured: kp = 10 with one stage at 0.7 rad/s diverges), three stages
# ~ k J omega (wl/omega)^3. kp is bounded above by the filter's lag (kp = 30 at 0.5 rad/s is
# unstable in the averaged system and in simulation; see README "Robust law").
# No leak: leak = 0.2 1/s lowers the 60 s tail (6e-6 J0) but J re-rises to 13 % of J0 after its
# first 1 % crossing, and in real time over DDS it ended at 29 % of J0 (README table).
# Searched with escvs-tune (README "Tuning the quadcopter robust config"), worst case over the
# whole inertia x0.7..x1.3 (docs/tuning/quad_inertia_scenarios.yaml), e.g.
#   escvs-tune config/quad_robust.yaml --out /tmp/quad_rt --space docs/tuning/quad_robust_space_rt.yaml \
#     --scenarios docs/tuning/quad_inertia_scenarios.yaml --objective settle --max-tail 1e-3 \
#     --duration 60 --timeout 300 --jobs 1 --seed 5
# These values are KEPT. The set that met every inertia target offline (omega 185 rad/s, kp 52,
# docs/tuning/quad_fast_offline.yaml) reached the Euler singularity in real time at 0.86 s and
# has a 0.54 J0 tail at 0.5 % noise; the best set with omega <= 30 (docs/tuning/quad_lowomega.yaml:
# tails <= 5.7e-4 J0 over x0.7..x1.3) crosses 1 % only at 3.35 s nominal, settles at 12-30 s,
# has a 0.11 J0 tail max at 0.5 % noise and diverged in real time (at 12.9 s; at load 3 it stayed
# above 1 % from 3.35 s on). This set, in real time: load 3, 1 % at 1.92 s (tail 8.6e-4 J0);
# load 5, 1 % at 0.87 s then the singularity at 2.8 s (650 of 1000 steps/s achieved).
# Missed here: settling (below 1 % only from 32 s) and inertia x1.3 (tail 0.11 J0).
# One params file for every tool: `ros2 run escvs_ros controller --ros-args --params-file config/quad.yaml`,
# the plant simulator node, escvs-run and the offline escvs-sim all read their own section.
escvs_controller:
  ros__parameters:
    # u = C*uhat + A*omega*cos(omega t), generalized accelerations (paper: c_i = c'_i / b_i)
    C: [20.5333, 31.6, 14.2308]            # [1/s^2 per unit uhat]  c1, c2, c3
    A: [6.6667e-4, 1.0e-3, 6.5385e-4]      # [rad/s]                a1, a2, a3
    k: 3.95                                 # learning gain
    omega: 25.0                             # dither frequency [rad/s]
    e: 4.0                                  # high-pass filter gain [1/s]
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]    # entry i drives this wrench component
    input_scale: [0.0075, 0.0075, 0.013]    # B = diag(I) [kg m^2]: torque = B*u
    rate_hz: 1000.0
    frame_id: base_link
    # robust options (off in config/quad.yaml)
    kp: 10.0                                # proportional path gain [s]
    lpf_stages: 3                           # low-pass stages on the demodulated signal
    lpf_cutoff: 0.7                         # [rad/s] per stage

quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]        # Ixx, Iyy, Izz [kg m^2]
    k_r: [0.1, 0.1, 0.15]                   # kr1, kr2, kr3 [N m s/rad]
    euler0: [0.1745, 0.2618, 0.2094]        # psi(0), theta(0), phi(0) [rad]
    euler_desired: [0.0, 0.0, 0.0]          # psi_d, theta_d, phi_d [rad]
    omega0: [0.0, 0.0, 0.0]                 # W(0) [rad/s]
    dt: 0.001                               # RK4 step [s]
    duration_s: 200.0                       # default run length [s] (not in the paper)
