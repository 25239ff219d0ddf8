cmake_minimum_required(VERSION 3.8)
project(robur_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MechanismState.msg"
  "msg/WingState.msg"
  "msg/DriveStatus.msg"
  "msg/DrivesStatus.msg"
  "srv/SetFlightRegime.srv"
  "srv/InjectFault.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
