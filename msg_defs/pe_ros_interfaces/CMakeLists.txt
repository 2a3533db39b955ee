cmake_minimum_required(VERSION 3.16)
project(pe_ros_interfaces NONE)
enable_language(C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)

include(cmake/drop_missing_include_dirs.cmake)

set(msg_files
  "msg/VehicleState.msg"
  "msg/FleetState.msg"
  "msg/FlowGrid.msg"
  "msg/CaptureEvent.msg"
  "msg/Assignment.msg"
  "msg/AssignmentArray.msg"
  "msg/RunStatus.msg"
  "msg/Encounter.msg"
  "msg/EncounterArray.msg"
  "msg/ZermeloVoronoiCells.msg"
  "msg/ReachabilityPlan.msg"
  "msg/FleetCommand.msg"
)
set(srv_files
  "srv/QueryFlow.srv"
  "srv/ResetScenario.srv"
  "srv/AssessEncounter.srv"
)

set(action_files
  "action/SolveCaptureGame.action"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  ${action_files}
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces action_msgs
)

# rosidl_generate_interfaces pulls in more imported targets (typesupport, Python); clean
# every imported target known at this point, before the generate step checks them.
pe_ros_drop_missing_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
