<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kb_ros2cli</name>
  <version>0.1.0</version>
  <description>The ros2 command line's verbs for this suite (the ros2 CLI is not on PyPI): kb_node, kb_topic, kb_service, kb_param, kb_lifecycle, kb_bag.</description>
  <maintainer email="maintainers@kb-force-control.invalid">kb_force_control maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>kb_common</exec_depend>
  <!-- kb_bag recover runs kb_bringup's kb_bag_recover executable; not declared: kb_bringup depends on
       this package (its runner's parameter and lifecycle clients), and a cycle would stop colcon -->
  <exec_depend>kb_analysis</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
