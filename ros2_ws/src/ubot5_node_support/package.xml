<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubot5_node_support</name>
  <version>0.1.0</version>
  <description>Small pieces the uBot-5 nodes share (log throttling, described parameters).</description>
  <maintainer email="maintainers@ubot5-ros.dev">uBot-5 ROS maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
