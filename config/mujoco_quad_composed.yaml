# Config kind: example of a composed stack (real time only, J from odometry; not a converging config:
# it converged in 1 of 9 real-time runs, see below).
# The quadcopter on MuJoCo composed like a robot stack: the plant publishes only what a robot
# would (odom, imu; ~/state for the analysis), the objective node builds J from the odometry
# (the paper's squared 3-2-1 Euler-angle error, as config/mujoco_quad.yaml's plant computes it),
# and the controller commands in the ros2_control shape: std_msgs/Float64MultiArray on
# /<controller>/commands, which mujoco_sim takes as a forward_command_controller would deliver
# it. Real time only (a Float64MultiArray carries no stamp for the lockstep handshake).
#   escvs-run config/mujoco_quad_composed.yaml --realtime --duration 20 --record DIR
#   escvs-analyze DIR
#   ros2 launch escvs_ros mujoco_composed.launch.py
objective:
  ros__parameters:
    input_type: odometry
    input_topic: odom
    terms: [euler]                          # J = (psi - psi_d)^2 + (theta - theta_d)^2 + (phi - phi_d)^2
    target_euler: [0.0, 0.0, 0.0]
    frame_id: world                         # = mujoco_sim.frame_id
    max_age_s: 0.5

escvs_controller:
  ros__parameters:
    # The controller set: docs/tuning/quad_channels_paper/best.yaml (three channels, one per Euler
    # angle, on the paper's C; tuned on the quadcopter for t_1pct, escvs-tune trial 268). The
    # paper's own set (k 3.95, omega 25, A ~1e-3) loses its gradient estimate behind the extra
    # DDS hop of this stack (a few ms of latency): it converged in 1 of 9 real-time runs.
    C: [20.5333, 31.6, 14.2308]            # [1/s^2 per unit uhat]  c1, c2, c3 (the paper's)
    A: [0.16465899080734306, 0.24698725127475826, 0.16149261424600067]   # [rad/s]
    k: 0.1615910077493232
    omega: 36.87349331952042               # [rad/s]
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    channels: [0, 1, 2]                     # one estimate per axis
    channel_ratios: [1.0, 1.18, 1.73]       # their dither frequencies / omega
    kp: 20.163551632254368
    lpf_cutoff: 6.9287846697382305
    lpf_stages: 3
    leak: 0.23051559709585107
    # Safe by default: uhat_limit 1 (C uhat <= 32 rad/s^2) and command_limit 1 N m per axis (about a
    # 0.25 m arm x 4 N of differential thrust; use your actuator's rating). This set's |uhat| stays
    # near 0.03 and its torques far below 1 N m, so neither binds in a converging run.
    uhat_limit: 1.0
    command_limit: [1.0, 1.0, 1.0]          # [N m]
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]    # B = diag(I) [kg m^2]
    rate_hz: 500.0                          # = the odometry rate (mujoco_sim telemetry_every 2)
    trigger: measurement                    # one command per J, at once: no timer phase between J and u
    command_type: float64_multi_array
    joints: [tau_x, tau_y, tau_z]           # one entry per actuator, as forward_command_controller's joints
    command_topic: forward_torque_controller/commands

mujoco_sim:
  ros__parameters:
    model: quadcopter_attitude.xml
    input: actuators
    actuators: [tau_x, tau_y, tau_z]
    input_axes: [torque.x, torque.y, torque.z]
    objective: [euler]                      # the truth for the analysis (~/state), not published
    objective_body: quadcopter
    target_euler: [0.0, 0.0, 0.0]
    publish_j: false                        # a robot does not publish J
    actuator_array_topic: forward_torque_controller/commands
    command_topic: wrench_command           # the stamped input is not used here
    frame_id: world
    child_frame_id: base_link
    start_on_command: true                  # start with the loop closed (the first J has gone round)
    telemetry_every: 2                      # odom / imu at 500 Hz (the objective node and J follow)
    qpos0: [0.0, 0.0, 0.0, 0.9834536400693527, 0.09190887949298547, 0.13834685985111964, 0.07233147360602107]
    qvel0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    dt: 0.001
    mode: realtime
    duration_s: 20.0
