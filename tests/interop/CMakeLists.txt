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
