if(NOT CycloneDDS_FOUND)
  message(FATAL_ERROR "link: CycloneDDS not found (install cyclonedds-dev cyclonedds-tools)")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/dds.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/ros2_idl.cmake)
openmaster_add_part(link DEPS openmaster::core PRIVATE_DEPS openmaster_msgs_idl openmaster_ros2_idl
                    CycloneDDS::ddsc Threads::Threads)
