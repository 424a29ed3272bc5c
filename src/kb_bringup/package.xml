<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kb_bringup</name>
  <version>0.1.0</version>
  <description>Runner (kb_run), ros2run, recorder and the study tools of the suite.</description>
  <maintainer email="maintainers@kb-force-control.invalid">kb_force_control maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>kb_common</exec_depend>
  <exec_depend>kb_tissue_sim</exec_depend>
  <exec_depend>kb_suite</exec_depend>
  <exec_depend>d2m2_description</exec_depend>
  <exec_depend>kb_ros2cli</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <exec_depend>mcap</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
