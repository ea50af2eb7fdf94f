# Moved out of config/ (issue 21): a tuner's starting point that does NOT converge as shipped;
# the tuned sets of this law are docs/tuning/quad_channels*/best.yaml and config/quad_robust.yaml.
# Quadcopter attitude ESC-VS, CHANNELS law: one estimate and one dither frequency per body axis,
# the paper's Table 2 plant values (exactly as in config/quad.yaml) and the gains of
# config/quad_robust.yaml. With one scalar estimate the body can only move along C: when the
# axes' inertias change by different factors the direction I^-1 C changes and J settles where
# that direction is tangent to its level set (README "Tuning"); one estimate per axis removes
# that set of equilibria.
#   channels [0, 1, 2]           one per torque axis;
#   channel_ratios [1, 1.18, 1.73]  omega_g = omega * r_g: the triple in [1, 1.8] farthest (15 %)
#                from the resonances r_a = r_b, r_a = 2 r_b, r_a = r_b + r_c, 2 r_a = r_b + r_c.
# This is a starting point for escvs-tune (docs/tuning/quad_channels_space.yaml); with these
# gains it does NOT converge: the beat between two channels (0.18 omega = 4.5 rad/s) is not
# fast against the loop (README "Channels").
# Safe by default (issue 17): uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis) and command_limit 1 N m
# per axis (about a 0.25 m arm x 4 N of differential thrust on this 0.0075 kg m^2 airframe), as in
# config/quad_robust.yaml. It still does not converge from the paper's start (60 s offline): without
# the limits uhat reached 4.3e3 and the command 1.5e3 N m before the Euler singularity ended the run;
# with them uhat and the torques are held at their bounds, the body spins (J 1.9e5 at 60 s) and the run completes.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]            # [1/s^2 per unit uhat]  c1, c2, c3
    A: [6.6667e-4, 1.0e-3, 6.5385e-4]      # [rad/s]                a1, a2, a3
    k: 3.95                                 # learning gain
    omega: 25.0                             # channel 0's dither frequency [rad/s]
    e: 4.0                                  # high-pass filter gain [1/s]
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]    # entry i drives this wrench component
    input_scale: [0.0075, 0.0075, 0.013]    # B = diag(I) [kg m^2]: torque = B*u
    rate_hz: 1000.0
    frame_id: base_link
    kp: 10.0                                # proportional path gain [s]
    lpf_stages: 3                           # low-pass stages on the demodulated signal
    lpf_cutoff: 0.7                         # [rad/s] per stage
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    uhat_limit: 1.0                         # |uhat| bound (anti-windup)
    command_limit: [1.0, 1.0, 1.0]          # [N m] per-axis torque bound

quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]        # Ixx, Iyy, Izz [kg m^2]
    k_r: [0.1, 0.1, 0.15]                   # kr1, kr2, kr3 [N m s/rad]
    euler0: [0.1745, 0.2618, 0.2094]        # psi(0), theta(0), phi(0) [rad]
    euler_desired: [0.0, 0.0, 0.0]          # psi_d, theta_d, phi_d [rad]
    omega0: [0.0, 0.0, 0.0]                 # W(0) [rad/s]
    dt: 0.001                               # RK4 step [s]
    duration_s: 200.0                       # default run length [s] (not in the paper)
