# ROS 2 interface package openmaster_msgs (build with colcon in a ROS 2 workspace).
# Not part of the OpenMaster CMake build: OpenMaster compiles the matching IDL in idl/ with
# CycloneDDS's idlc instead (cmake/OpenMasterIdl.cmake). Both give the same DDS type names
# (openmaster_msgs::msg::dds_::MasterState_, ...) and the same XCDR1 bytes.
cmake_minimum_required(VERSION 3.8)
project(openmaster_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MasterState.msg"
  "msg/FollowerState.msg"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
