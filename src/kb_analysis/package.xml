<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kb_analysis</name>
  <version>0.1.0</version>
  <description>Analysis of recorded runs: metrics, the paper's figures and reports from rosbag2 bags.</description>
  <maintainer email="maintainers@kb-force-control.invalid">kb_force_control maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>kb_common</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
