<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>virtual_kc</name>
  <version>0.1.0</version>
  <description>
    Virtual K&amp;C (kinematics and compliance) rig for passenger-car suspensions:
    quasi-static elastokinematic solver, K&amp;C test sequences, ROS 2 rig and replay nodes,
    MCAP and Rerun recording.
  </description>
  <maintainer email="maintainers@virtual-kc.invalid">virtual_kc maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 runtime -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- Python libraries available as rosdep keys -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- optional speed-up: the solver falls back to numpy without it -->
  <exec_depend>python3-numba</exec_depend>

  <!-- Not declared here because they are pip-only (no rosdep key / Ubuntu package):
       mcap (MCAP writer) and rerun-sdk (Rerun viewer sink).
       Install them with `pip install mcap rerun-sdk` (see README.md). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
