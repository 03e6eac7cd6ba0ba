cmake_minimum_required(VERSION 3.8)
project(ubot5_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BalanceState.msg"
  "msg/ComplianceState.msg"
  "msg/ContactEvent.msg"
  "msg/NavigatorStatus.msg"
  "msg/TareState.msg"
  "action/ApplyForceProfile.action"
  "action/Grasp.action"
  "action/ReduceStiction.action"
  "srv/ApplyEndpointForce.srv"
  "srv/ConfigureGrid.srv"
  "srv/GetSensingPosture.srv"
  "srv/RemoveObjects.srv"
  "srv/SetControlMode.srv"
  "srv/SetGoals.srv"
  "srv/SetPayload.srv"
  "srv/SetStart.srv"
  "srv/SpawnBucket.srv"
  "srv/SpawnWalls.srv"
  DEPENDENCIES action_msgs builtin_interfaces geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
