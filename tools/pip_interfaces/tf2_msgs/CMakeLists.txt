# pip mode only (tools/build_interfaces.py): tf2_msgs' definitions with the wheels' CMake fix.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

include(${PE_ROS_CMAKE_DIR}/drop_missing_include_dirs.cmake)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  "action/LookupTransform.action"
  DEPENDENCIES builtin_interfaces geometry_msgs action_msgs
)

pe_ros_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
