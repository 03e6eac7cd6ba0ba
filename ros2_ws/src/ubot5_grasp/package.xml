<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubot5_grasp</name>
  <version>0.1.0</version>
  <description>Bimanual grasp-by-probing action server for the uBot-5 (thesis chapter 6): probing for contact normals with compliant end-effectors, the wrench-residual grasp controller, squeeze, lift and hold.</description>
  <maintainer email="maintainers@ubot5-ros.dev">uBot-5 ROS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ubot5_interfaces</exec_depend>
  <exec_depend>ubot5_node_support</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ubot5_force</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
