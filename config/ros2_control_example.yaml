# Config kind: template for a ros2_control robot (the controller of Table 1; no plant, nothing to run offline).
# ESC-VS driving a ros2_control robot through an effort forward_command_controller.
#
# ros2_control's effort forward_command_controller subscribes std_msgs/Float64MultiArray on
# /<controller>/commands and applies data[i] to joints[i]. escvs_controller with
# command_type float64_multi_array publishes exactly that: the entries of C/A whose axis is not
# 'none', in entry order, one per name of its 'joints' list. Keep both 'joints' lists identical.
#
# Use this file next to your robot's controller_manager YAML:
#   ros2 run escvs_ros controller --ros-args --params-file ros2_control_example.yaml
# (the controller_manager reads its own sections; escvs_controller ignores them, and the
# controller_manager ignores escvs_controller's).
#
# Here: three reaction-wheel motors (effort interfaces rw_x_joint, rw_y_joint, rw_z_joint)
# with the satellite case's gains; the objective J (std_msgs/Float64) comes from your state
# estimator on the topic 'J' (remap with -r J:=/your/cost).

controller_manager:
  ros__parameters:
    update_rate: 1000                        # [Hz]
    wheel_effort_controller:
      type: forward_command_controller/ForwardCommandController

wheel_effort_controller:
  ros__parameters:
    joints: [rw_x_joint, rw_y_joint, rw_z_joint]
    interface_name: effort

escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [4.167e-5, 6.25e-5, 5.55e-5, -8.3e-3, -2.5e-3, -3.3e-3]
    k: 2.4
    omega: 36.0                              # [rad/s]
    e: 15.0                                  # [1/s]
    # entries 1-3 are published (the wheel torques), entries 4-6 are computed only
    axes: [torque.x, torque.y, torque.z, none, none, none]
    # effort on a wheel joint = motor torque on the wheel = -tau_RW (the body feels +tau_RW,
    # the torque of the paper's model), hence B = -diag(I) for entries 1-3
    input_scale: [-1.0, -2.0, -3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    command_type: float64_multi_array
    joints: [rw_x_joint, rw_y_joint, rw_z_joint]       # = wheel_effort_controller.joints
    command_topic: /wheel_effort_controller/commands
    # Safe by default: command_limit bounds each published wheel effort (set your motors' rating;
    # 0.5 N m here, entries 4-6 are computed only and never published) and uhat_limit 3 bounds the
    # estimate (anti-windup), as config/satellite_channels.yaml.
    command_limit: [0.5, 0.5, 0.5, 1000000.0, 1000000.0, 1000000.0]   # [N m] your motors' limits
    uhat_limit: 3.0                          # |uhat| bound (anti-windup), as config/satellite_channels.yaml
