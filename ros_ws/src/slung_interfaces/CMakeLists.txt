cmake_minimum_required(VERSION 3.8)
project(slung_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/LoadState.msg"
  "msg/WallForce.msg"
  "msg/TrackedAngle.msg"
  "msg/DragEstimate.msg"
  "msg/DivergenceStatus.msg"
  "msg/FreestreamSpeed.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
