# Config kind: paper reproduction on MuJoCo (the controller of Table 2, kept exactly).
# Quadcopter attitude ESC-VS on the MuJoCo physics engine: the paper's Table 2 (same controller
# as config/quad.yaml), plant = plant_sims/models/quadcopter_attitude.xml (free body, inertia
# diag(0.0075, 0.0075, 0.013) kg m^2, rotational drag k_r = diag(0.1, 0.1, 0.15) N m s/rad).
#   escvs-run config/mujoco_quad.yaml --duration 20 --record DIR
#   mujoco_sim --ros-args --params-file config/mujoco_quad.yaml
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]            # [1/s^2 per unit uhat]  c1, c2, c3
    A: [6.6667e-4, 1.0e-3, 6.5385e-4]      # [rad/s]                a1, a2, a3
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
    model: quadcopter_attitude.xml          # shipped in plant_sims/models/
    input: actuators                        # body-frame torques through the site actuators
    actuators: [tau_x, tau_y, tau_z]
    input_axes: [torque.x, torque.y, torque.z]
    objective: [euler]                      # J = squared 3-2-1 Euler-angle error (the paper's)
    objective_body: quadcopter
    target_euler: [0.0, 0.0, 0.0]           # psi_d, theta_d, phi_d [rad]
    # the paper's euler0 = (psi, theta, phi) = (0.1745, 0.2618, 0.2094) rad as the free joint's
    # quaternion (w, x, y, z) = plant_sims.mujoco_objectives.euler321_to_quat_wxyz(*euler0)
    qpos0: [0.0, 0.0, 0.0, 0.9834536400693527, 0.09190887949298547, 0.13834685985111964, 0.07233147360602107]
    qvel0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # linear (world) and body rates [rad/s]
    dt: 0.001                               # MuJoCo RK4 step [s]
    duration_s: 200.0
