# Interoperability: a subscriber written only from the .msg-derived IDL (msg/idl), compiled with
# its own idlc output and CycloneDDS, no OpenMaster header or library, receives MasterState and
# the PoseStamped view from an OpenMaster publisher in another process: a test publisher with a
# known pattern, and `openmaster console --transport dds`.
include(${PROJECT_SOURCE_DIR}/cmake/OpenMasterIdl.cmake)
openmaster_idl_library(interop_idl FILES
  builtin_interfaces/msg/Time.idl
  std_msgs/msg/Header.idl
  geometry_msgs/msg/Point.idl
  geometry_msgs/msg/Quaternion.idl
  geometry_msgs/msg/Pose.idl
  geometry_msgs/msg/PoseStamped.idl
  openmaster_msgs/msg/MasterState.idl)

add_executable(interop_idl_subscriber idl_subscriber.cpp)
target_link_libraries(interop_idl_subscriber PRIVATE interop_idl CycloneDDS::ddsc)
target_compile_options(interop_idl_subscriber PRIVATE ${OPENMASTER_WARNINGS})

add_executable(interop_openmaster_publisher openmaster_publisher.cpp)
target_link_libraries(interop_openmaster_publisher PRIVATE openmaster::link)
openmaster_target_defaults(interop_openmaster_publisher)

add_test(NAME interop.idl_only_subscriber
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_interop.sh
                 $<TARGET_FILE:interop_openmaster_publisher> $<TARGET_FILE:interop_idl_subscriber>)
set_tests_properties(interop.idl_only_subscriber PROPERTIES TIMEOUT 60)

# The same subscriber against `openmaster console --transport dds` (the Done-when publisher).
add_test(NAME interop.idl_only_subscriber_console
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_interop_console.sh
                 $<TARGET_FILE:openmaster> $<TARGET_FILE:interop_idl_subscriber>)
set_tests_properties(interop.idl_only_subscriber_console PROPERTIES TIMEOUT 120)

# The follower's ros2_joint command topics (issue 21) decoded by a subscriber that knows them as a
# ROS 2 node does: IDL written from ROS 2's .msg definitions (ros2_msgs/, the form
# rosidl_generator_dds_idl gives them), compiled by idlc with no type information (-t: matched by
# type name alone, as rmw_cyclonedds does), and the CycloneDDS C API; no OpenMaster header,
# library or IDL. The test runs console → follower --endpoint ros2_joint (each command_type) →
# robot-sim as processes, with the subscriber on the command topics.
set(_ros2_msgs_dir ${CMAKE_CURRENT_SOURCE_DIR}/ros2_msgs)
set(_ros2_msgs_out ${CMAKE_CURRENT_BINARY_DIR}/interop_ros2_msgs)
set(_ros2_msgs_files
  builtin_interfaces/msg/Time.idl
  builtin_interfaces/msg/Duration.idl
  std_msgs/msg/Header.idl
  std_msgs/msg/MultiArrayDimension.idl
  std_msgs/msg/MultiArrayLayout.idl
  std_msgs/msg/Float64MultiArray.idl
  sensor_msgs/msg/JointState.idl
  trajectory_msgs/msg/JointTrajectoryPoint.idl
  trajectory_msgs/msg/JointTrajectory.idl
  geometry_msgs/msg/Point.idl
  geometry_msgs/msg/Quaternion.idl
  geometry_msgs/msg/Pose.idl
  geometry_msgs/msg/PoseStamped.idl
  crtk_msgs/msg/StringStamped.idl)
set(_ros2_msgs_all "")
foreach(rel IN LISTS _ros2_msgs_files)
  list(APPEND _ros2_msgs_all ${_ros2_msgs_dir}/${rel})
endforeach()
set(_ros2_msgs_sources "")
foreach(rel IN LISTS _ros2_msgs_files)
  get_filename_component(rel_dir ${rel} DIRECTORY)
  get_filename_component(name ${rel} NAME_WE)
  set(c_file ${_ros2_msgs_out}/${rel_dir}/${name}.c)
  set(h_file ${_ros2_msgs_out}/${rel_dir}/${name}.h)
  add_custom_command(
    OUTPUT ${c_file} ${h_file}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_ros2_msgs_out}
    COMMAND ${OPENMASTER_IDLC} -t -x final -l c -b ${_ros2_msgs_dir} -I ${_ros2_msgs_dir}
            -o ${_ros2_msgs_out} ${_ros2_msgs_dir}/${rel}
    DEPENDS ${_ros2_msgs_all}
    COMMENT "idlc -t ${rel} (interop)"
    VERBATIM)
  list(APPEND _ros2_msgs_sources ${c_file} ${h_file})
endforeach()
add_library(interop_ros2_msgs STATIC ${_ros2_msgs_sources})
target_include_directories(interop_ros2_msgs PUBLIC ${_ros2_msgs_out})
target_link_libraries(interop_ros2_msgs PUBLIC CycloneDDS::ddsc)
set_target_properties(interop_ros2_msgs PROPERTIES LINKER_LANGUAGE C)

add_executable(interop_joint_command_subscriber joint_command_subscriber.cpp)
target_link_libraries(interop_joint_command_subscriber PRIVATE interop_ros2_msgs)
target_compile_options(interop_joint_command_subscriber PRIVATE ${OPENMASTER_WARNINGS})
target_compile_features(interop_joint_command_subscriber PRIVATE cxx_std_20)

foreach(command_type joint_state float64_multi_array joint_trajectory)
  add_test(NAME interop.idl_only_joint_command_${command_type}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_interop_joint_command.sh
                   $<TARGET_FILE:openmaster> $<TARGET_FILE:interop_joint_command_subscriber>
                   ${command_type})
  # One session at a time, as the test_apps sessions (tests/apps/CMakeLists.txt): four real-time
  # processes paced to the wall clock.
  set_tests_properties(interop.idl_only_joint_command_${command_type} PROPERTIES TIMEOUT 90
                       RESOURCE_LOCK openmaster_sessions)
endforeach()

# The CRTK command topics (servo_cp, jaw/servo_jp, state_command) through link/crtk_topics.hpp,
# decoded by the same IDL-only subscriber (--type crtk) from a known pattern.
add_executable(interop_crtk_publisher crtk_publisher.cpp)
target_link_libraries(interop_crtk_publisher PRIVATE openmaster::link)
openmaster_target_defaults(interop_crtk_publisher)
add_test(NAME interop.idl_only_crtk_commands
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_interop_crtk.sh
                 $<TARGET_FILE:interop_crtk_publisher> $<TARGET_FILE:interop_joint_command_subscriber>)
set_tests_properties(interop.idl_only_crtk_commands PROPERTIES TIMEOUT 60)

# The same session with the crtk endpoint (robot-sim and follower --endpoint crtk): the
# subscriber decodes the follower's servo_cp, jaw/servo_jp and state_command.
add_test(NAME interop.idl_only_crtk_session_commands
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_interop_joint_command.sh
                 $<TARGET_FILE:openmaster> $<TARGET_FILE:interop_joint_command_subscriber> crtk)
set_tests_properties(interop.idl_only_crtk_session_commands PROPERTIES TIMEOUT 90
                     RESOURCE_LOCK openmaster_sessions)
