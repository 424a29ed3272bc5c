<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kb_force_control</name>
  <version>0.1.0</version>
  <description>What runs beside a real robot: Kalman force filter, force reference and the adaptive Kelvin-Boltzmann force controller.</description>
  <maintainer email="maintainers@kb-force-control.invalid">kb_force_control maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>d2m2_description</exec_depend>
  <exec_depend>kb_common</exec_depend>
  <exec_depend>python3-filterpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
