<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cyl_arm_ga</name>
  <version>0.1.0</version>
  <description>Genetic-algorithm tuning of the SMC gains: episodes over ROS and in process, optimizer node.</description>
  <maintainer email="maintainers@cyl-arm.dev">cyl_arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cyl_arm_interface</exec_depend>
  <exec_depend>cyl_arm_model</exec_depend>
  <exec_depend>cyl_arm_sim</exec_depend>
  <exec_depend>cyl_arm_smc</exec_depend>
  <exec_depend>cyl_arm_bag</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
