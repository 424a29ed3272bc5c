<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>d2m2_description</name>
  <version>0.1.0</version>
  <description>URDF of a documented 5-DOF direct-drive stand-in for the D2M2 robot, and Pinocchio model helpers.</description>
  <maintainer email="maintainers@kb-force-control.invalid">kb_force_control maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
