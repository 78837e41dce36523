# The one message of ROS 2's tf2_msgs this project publishes (/tf), built from its
# definition because tf2_msgs is not on PyPI. Same package and type name, same
# definition: the same type hash as a full ROS install's, so RViz, Foxglove and tf2
# tools on another machine read /tf. On a full ROS install (SANM_ROS=system) the
# bootstrap skips this package and the system's tf2_msgs is used.
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
