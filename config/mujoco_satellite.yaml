# Config kind: paper reproduction on MuJoCo (the controller of Table 1, kept exactly).
# Satellite attitude ESC-VS with three reaction wheels on the MuJoCo physics engine: the
# paper's Table 1 controller (same as config/satellite.yaml), plant =
# plant_sims/models/satellite_rw.xml (free bus, three wheels on hinge joints, no gravity,
# damping D = diag(0.2, 0.4, 0.6) N m s/rad on the body rates).
# Note: the bus is diag(1, 2, 3) kg m^2 and the wheels are thin discs (spin 0.005, transverse
# 0.0025 kg m^2), so the body's I (without the wheels' spin inertias) is diag(1.005, 2.005,
# 3.005): the paper's diag(1, 2, 3) is a flat plate (Ixx + Iyy = Izz) and cannot carry real
# wheels (see the comment in the MJCF file).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [4.167e-5, 6.25e-5, 5.55e-5, -8.3e-3, -2.5e-3, -3.3e-3]
    k: 2.4
    omega: 36.0                              # [rad/s]
    e: 15.0                                  # [1/s]
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    # Safe by default: uhat_limit 3 (C_i * 3 = 10.1, 10.3, 6.9 rad/s^2 of body acceleration) and
    # command_limit 12/24/24 N m per wheel (entries 4-6 computed only, the same bounds), as
    # config/satellite_channels.yaml. Measured offline (escvs-sim, the paper's start): |uhat| <= 1.87,
    # |torque| <= 6.3/12.8/12.9 N m, so neither binds there and the run is unchanged by them.
    uhat_limit: 3.0
    command_limit: [12.0, 24.0, 24.0, 12.0, 24.0, 24.0]   # [N m]

mujoco_sim:
  ros__parameters:
    model: satellite_rw.xml                  # shipped in plant_sims/models/
    input: actuators                         # ctrl = tau_RW, the wheel torque on the bus [N m]
    actuators: [rw_x, rw_y, rw_z]
    input_axes: [torque.x, torque.y, torque.z]
    objective: [orientation]                 # J = |vec(conj(Qd) Q)|^2 (the paper's)
    objective_body: satellite
    target_quat: [0.0, 0.0, 0.0, 1.0]        # Qd (x, y, z, w)
    # the paper's Q(0) = (0.57, 0.57, 0.57, 0.159) normalised, as (w, x, y, z); wheels at 0 rad
    qpos0: [0.0, 0.0, 0.0, 0.15900151052152497, 0.570005415077165, 0.570005415077165, 0.570005415077165, 0.0, 0.0, 0.0]
    # linear (world), body rates W(0) = 0.01 rad/s, wheel hinge rates (W_RW - W = 0 - 0.01)
    qvel0: [0.0, 0.0, 0.0, 0.01, 0.01, 0.01, -0.01, -0.01, -0.01]
    dt: 0.001
    duration_s: 200.0
