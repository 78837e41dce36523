cmake_minimum_required(VERSION 3.8)
project(sanm_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/CableState.msg"
  "msg/QuadrotorState.msg"
  "msg/SystemState.msg"
  "msg/PayloadWrenchCommand.msg"
  "msg/SanmDiagnostics.msg"
  "msg/CableSetpoint.msg"
  "msg/CableSetpoints.msg"
  "msg/VehicleSetpoint.msg"
  "msg/QuadrotorCommand.msg"
  "msg/Disturbances.msg"
  "msg/RunStatus.msg"
  "msg/LinkStatus.msg"
  "msg/NodeParameters.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
