<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cyl_arm_smc</name>
  <version>0.1.0</version>
  <description>Sliding-mode control laws (SMC, boundary layer, Fuzzy-SMC) and the controller node.</description>
  <maintainer email="maintainers@cyl-arm.dev">cyl_arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cyl_arm_interface</exec_depend>
  <exec_depend>cyl_arm_model</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
