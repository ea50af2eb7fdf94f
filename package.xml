<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>escvs_ros</name>
  <version>0.1.0</version>
  <description>
    Model-free extremum seeking control for vibrational stabilization (ESC-VS) of rigid bodies:
    a ROS-free numerical core, rclpy controller/injector/recorder nodes, plant simulators and
    offline tools.
  </description>
  <maintainer email="escvs@example.com">escvs_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 message and client packages (on this project's machines they come from the
       PyPI wheels pinned in requirements.txt; in a ROS install they come from rosdep). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>

  <!-- Third-party Python (rosdep keys from rosdistro rosdep/python.yaml).
       Note: the python3-numba key resolves on Debian but on Ubuntu only for bionic/focal,
       so `rosdep install` on Ubuntu noble needs `-r` or a pip install of numba. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosbags (pure-Python rosbag2 reader/writer, pinned in requirements.txt) has no rosdep
       key: rosdistro's rosdep/python.yaml has neither python3-rosbags nor a -pip key for it.
       An unresolvable key would make `rosdep install` fail, so it is not declared here;
       install it with pip (pip install -r requirements.txt). If a key is added upstream:
  <exec_depend>python3-rosbags-pip</exec_depend>
  -->
  <!-- mujoco (the MuJoCo physics engine of the mujoco_sim plant, pinned in requirements.txt
       with the packages its wheel requires): install it with pip as well. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-scipy</test_depend>

  <export>
    <build_type>ament_python</build_type>
    <rosdoc2>rosdoc2.yaml</rosdoc2>
  </export>
</package>
