# Config kind: converging from the paper's start (not from starts with a sign flipped, see below).
# Converges (checked offline by test/test_configs.py, from this file's initial state): J reaches 1 % of J0 by 2.5 s.
# Quadcopter with four rotors (docs/tuning/mujoco_quad_rotors.yaml), TUNED: escvs-tune on the offline
# MuJoCo loop (40 trials, the default batch of 8 runs of 20 s: delay 0-20 ms, noise 0-0.1 % of
# J0, worst case scored; trial 37, values rounded to 6 digits):
#   escvs-tune docs/tuning/mujoco_quad_rotors.yaml --trials 40 --duration 20 --out DIR
# The paper's Table 2 set does not converge through the 20 ms rotor lag (J stays near J0, and
# diverges under the batch's delays); this one reaches 1 % of J0 in about 2 s from the paper's
# start. Verified offline from several starts: python scripts/mujoco_crosscheck.py --rotors
# (docs/howto/mujoco.md "A model that is not the paper's"). Like every one-estimate law it moves the body only
# along one direction (docs/howto/tune.md "Tuning"): from starts off that direction (e.g. a sign of the
# paper's euler0 flipped) it does not converge, nor does the paper's set on its own quadcopter.
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]             # Table 2
    A: [0.000484821, 0.000727228, 0.000475498]
    k: 1.47419
    omega: 15.7974                          # [rad/s]
    e: 0.0                                  # high-pass filter off
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]    # B = diag(I) [kg m^2]
    rate_hz: 1000.0
    frame_id: base_link
    # Safe by default: uhat_limit 1 (C uhat <= 32 rad/s^2 on any axis) and command_limit 1 N m per
    # axis (about a 0.25 m arm x 4 N of differential thrust; no rating is given for this airframe:
    # use your actuator's). Measured offline (escvs-sim, the paper's start): |uhat| <= 0.56 and
    # |torque| <= 0.13 N m, so neither binds there and the run is unchanged by them.
    uhat_limit: 1.0
    command_limit: [1.0, 1.0, 1.0]          # [N m]
    leak: 0.275032                          # [1/s]
    demod_phase: -0.130814                  # [rad]

mujoco_sim:
  ros__parameters:
    model: quadcopter_rotors.xml            # shipped in plant_sims/models/
    input: actuators
    actuators: [rotor_fl, rotor_fr, rotor_rl, rotor_rr]
    input_axes: [torque.x, torque.y, torque.z]
    # thrust of rotor j = mixer_offset[j] + mixer[j, :] . (tau_x, tau_y, tau_z) [N] (see the MJCF)
    mixer: [2.0, -2.0, 16.0,
            -2.0, -2.0, -16.0,
            2.0, 2.0, -16.0,
            -2.0, 2.0, 16.0]
    mixer_offset: [1.22625, 1.22625, 1.22625, 1.22625]   # m g / 4 [N]: hover
    keyframe: hover                         # rotor thrusts (act) at hover
    objective: [euler]                      # J = squared 3-2-1 Euler-angle error
    objective_body: quadcopter
    target_euler: [0.0, 0.0, 0.0]
    # the paper's euler0 (psi, theta, phi) = (0.1745, 0.2618, 0.2094) rad, at 1 m height
    qpos0: [0.0, 0.0, 1.0, 0.9834536400693527, 0.09190887949298547, 0.13834685985111964, 0.07233147360602107]
    qvel0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 60.0
