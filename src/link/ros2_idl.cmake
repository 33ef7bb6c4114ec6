# The standard ROS 2 types the patient-side endpoints speak besides msg/idl's (ros2_idl/):
# std_msgs/Float64MultiArray (ros2_controllers forward command controller),
# trajectory_msgs/JointTrajectory (joint trajectory controller), crtk_msgs/StringStamped
# (CRTK state_command). Compiled like openmaster_idl_library, with msg/idl on the include path
# (they use its std_msgs/Header); linked privately into openmaster::link.
set(OPENMASTER_ROS2_IDL_DIR ${CMAKE_CURRENT_SOURCE_DIR}/ros2_idl)
set(OPENMASTER_ROS2_IDL_FILES
  builtin_interfaces/msg/Duration.idl
  std_msgs/msg/MultiArrayDimension.idl
  std_msgs/msg/MultiArrayLayout.idl
  std_msgs/msg/Float64MultiArray.idl
  trajectory_msgs/msg/JointTrajectoryPoint.idl
  trajectory_msgs/msg/JointTrajectory.idl
  crtk_msgs/msg/StringStamped.idl)
set(_ros2_out ${CMAKE_CURRENT_BINARY_DIR}/openmaster_ros2_idl)
set(_ros2_all "")
foreach(rel IN LISTS OPENMASTER_ROS2_IDL_FILES)
  list(APPEND _ros2_all ${OPENMASTER_ROS2_IDL_DIR}/${rel})
endforeach()
set(_ros2_sources "")
foreach(rel IN LISTS OPENMASTER_ROS2_IDL_FILES)
  get_filename_component(rel_dir ${rel} DIRECTORY)
  get_filename_component(name ${rel} NAME_WE)
  set(c_file ${_ros2_out}/${rel_dir}/${name}.c)
  set(h_file ${_ros2_out}/${rel_dir}/${name}.h)
  add_custom_command(
    OUTPUT ${c_file} ${h_file}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_ros2_out}
    COMMAND ${OPENMASTER_IDLC} -l c -b ${OPENMASTER_ROS2_IDL_DIR} -I ${OPENMASTER_ROS2_IDL_DIR}
            -I ${PROJECT_SOURCE_DIR}/msg/idl -o ${_ros2_out} ${OPENMASTER_ROS2_IDL_DIR}/${rel}
    DEPENDS ${_ros2_all}
    COMMENT "idlc ${rel}"
    VERBATIM)
  list(APPEND _ros2_sources ${c_file} ${h_file})
endforeach()
add_library(openmaster_ros2_idl STATIC ${_ros2_sources})
target_include_directories(openmaster_ros2_idl PUBLIC ${_ros2_out})
target_link_libraries(openmaster_ros2_idl PUBLIC openmaster_msgs_idl CycloneDDS::ddsc)
set_target_properties(openmaster_ros2_idl PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)
