# Template params file for a new rigid body (docs/howto/your_robot.md): attitude regulation with
# three body torques, J = squared 3-2-1 Euler-angle error built by the objective node from the
# robot's odometry. Start values: config/quad_robust.yaml's gains (C and A are accelerations,
# so they carry over between bodies of similar damping rate); what to change is marked CHANGE.
#   ros2 run escvs_ros objective  --ros-args --params-file your_robot.yaml -r odom:=/my_robot/odom -r J_true:=J
#   ros2 run escvs_ros controller --ros-args --params-file your_robot.yaml -r command:=/my_robot/wrench_cmd
escvs_controller:
  ros__parameters:
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]        # CHANGE: your body's inertia diag [kg m^2] (mass [kg] for force axes)
    C: [20.5333, 31.6, 14.2308]                 # [rad/s^2 per unit uhat]; C_i * uhat_limit * B_i <= your torque limit
    A: [0.989, 1.483, 0.970]                    # [rad/s] dither velocity amplitude; ripple ~ A / omega [rad]
    k: 0.111                                    # learning gain: sets the averaged loop's speed (see the page)
    omega: 49.2                                 # [rad/s]: >= 2x the damping rate, <= 2 pi rate_hz / 10
    e: 0.0
    rate_hz: 1000.0                             # CHANGE: your control rate [Hz] (J should arrive at least as fast)
    channels: [0, 1, 2]                         # one estimate and one dither frequency per axis
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 8.63                                    # [s] proportional path: needs damping_rate * kp > 1
    lpf_cutoff: 29.9                            # [rad/s]
    lpf_stages: 3
    leak: 0.18                                  # [1/s]
    bounded_ref: 0.138                          # bounded update: J of the same order as this is "far"
    uhat_limit: 1.0
    command_limit: [1.0, 1.0, 1.0]              # CHANGE: your actuators' torque limits [N m]
    j_timeout_s: 0.1                            # [s] no J for this long: safe output (zero command)
    frame_id: base_link                         # CHANGE: the frame your wrench command is in
objective:
  ros__parameters:
    input_type: odometry
    terms: [euler]                              # the paper's quadcopter J; orientation / position terms exist too
    target_euler: [0.0, 0.0, 0.0]               # CHANGE: desired (psi, theta, phi) [rad]
    frame_id: odom                              # CHANGE: header.frame_id of your odometry
