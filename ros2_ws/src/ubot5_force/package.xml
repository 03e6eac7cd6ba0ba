<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubot5_force</name>
  <version>0.1.0</version>
  <description>Pinocchio-based endpoint force estimator and kinematic-conditioning tools for the uBot-5 arms.</description>
  <maintainer email="maintainers@ubot5-ros.dev">uBot-5 ROS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ubot5_description</exec_depend>
  <exec_depend>ubot5_interfaces</exec_depend>
  <exec_depend>ubot5_node_support</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
