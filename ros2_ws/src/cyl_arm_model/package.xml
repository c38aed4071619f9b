<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cyl_arm_model</name>
  <version>0.1.0</version>
  <description>The dynamics of the 3-DOF cylindrical (RPP) arm and its parameters, for the plant and the controller alike.</description>
  <maintainer email="maintainers@cyl-arm.dev">cyl_arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
