<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>millbot_planner</name>
  <version>0.1.0</version>
  <description>Tool paths (CSV, parametric, G-code), time law and inverse kinematics to joint trajectories; planner node.</description>
  <maintainer email="dev@millbot.invalid">millbot developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>millbot_common</exec_depend>
  <exec_depend>millbot_dynamics</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
