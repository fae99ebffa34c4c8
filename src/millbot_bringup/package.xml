<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>millbot_bringup</name>
  <version>0.1.0</version>
  <description>Runner, recorder node, in-process simulation and offline bag comparison.</description>
  <maintainer email="dev@millbot.invalid">millbot developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>millbot_common</exec_depend>
  <exec_depend>millbot_dynamics</exec_depend>
  <exec_depend>millbot_planner</exec_depend>
  <exec_depend>millbot_fuzzy_ctrl</exec_depend>
  <exec_depend>millbot_cutting</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
