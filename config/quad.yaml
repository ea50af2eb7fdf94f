# Config kind: paper reproduction (Table 2, kept exactly).
# Quadcopter attitude ESC-VS: the paper's Table 2, values exactly as printed.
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

quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]        # Ixx, Iyy, Izz [kg m^2]
    k_r: [0.1, 0.1, 0.15]                   # kr1, kr2, kr3 [N m s/rad]
    euler0: [0.1745, 0.2618, 0.2094]        # psi(0), theta(0), phi(0) [rad]
    euler_desired: [0.0, 0.0, 0.0]          # psi_d, theta_d, phi_d [rad]
    omega0: [0.0, 0.0, 0.0]                 # W(0) [rad/s]
    dt: 0.001                               # RK4 step [s]
    duration_s: 200.0                       # default run length [s] (not in the paper)
