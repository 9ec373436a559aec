cmake_minimum_required(VERSION 3.8)
project(uv_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BodyCommand.msg"
  "msg/ThrusterCommand.msg"
  "msg/VehicleState.msg"
  "msg/Depth.msg"
  "msg/SonarPing.msg"
  "msg/LinkStatus.msg"
  "msg/InterpreterStatus.msg"
  "msg/ControllerStatus.msg"
  "msg/SupervisorStatus.msg"
  "msg/BottomFollowStatus.msg"
  "msg/AutopilotStatus.msg"
  "msg/SyncDone.msg"
  "srv/SetMode.srv"
  "srv/SetSetpoint.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
