# Moved out of config/ (issue 21): the tuner's starting point of config/mujoco_quad_rotors_tuned.yaml;
# with the paper's Table 2 gains it does NOT converge through the 20 ms rotor lag (J ends near 1.9 J0
# after 10 s offline). Kept as the rotor plant's reference file (test/test_mujoco_offline.py).
# Quadcopter attitude ESC-VS with the four rotors as actuators (not one of the paper's plants),
# plant = plant_sims/models/quadcopter_rotors.xml: free body under gravity, the paper's inertia
# and drag, four rotor thrusts (20 ms motor lag, 0..4 N) mixed from the commanded body torque,
# hover thrust held. The controller starts from the paper's Table 2 (config/mujoco_quad.yaml).
#   escvs-sim docs/tuning/mujoco_quad_rotors.yaml --duration 20 --out DIR
#   escvs-run docs/tuning/mujoco_quad_rotors.yaml --duration 20 --out DIR
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]            # [1/s^2 per unit uhat]
    A: [6.6667e-4, 1.0e-3, 6.5385e-4]      # [rad/s]
    k: 3.95
    omega: 25.0                             # [rad/s]
    e: 4.0                                  # [1/s]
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
