# IDL → C with CycloneDDS's idlc (Debian cyclonedds-tools), at build time.
#
# openmaster_idl_library(<target> FILES <pkg>/msg/<Type>.idl ... [BASE_DIR <dir>])
#   Compiles each IDL file (relative to BASE_DIR, default ${PROJECT_SOURCE_DIR}/msg/idl) into
#   <binary dir>/<target>/<pkg>/msg/<Type>.{c,h} and builds them into static library <target>,
#   which links CycloneDDS::ddsc and exposes the generated headers as "<pkg>/msg/<Type>.h".
#   List every IDL a file includes as well (idlc compiles one file per call).
find_program(OPENMASTER_IDLC idlc)

function(openmaster_idl_library target)
  cmake_parse_arguments(ARG "" "BASE_DIR" "FILES" ${ARGN})
  if(NOT ARG_BASE_DIR)
    set(ARG_BASE_DIR ${PROJECT_SOURCE_DIR}/msg/idl)
  endif()
  if(NOT OPENMASTER_IDLC)
    message(FATAL_ERROR "openmaster_idl_library(${target}): idlc not found (install cyclonedds-tools)")
  endif()
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/${target})
  set(sources "")
  set(all_idl "")
  foreach(rel IN LISTS ARG_FILES)
    list(APPEND all_idl ${ARG_BASE_DIR}/${rel})
  endforeach()
  foreach(rel IN LISTS ARG_FILES)
    get_filename_component(rel_dir ${rel} DIRECTORY)
    get_filename_component(name ${rel} NAME_WE)
    set(c_file ${out_dir}/${rel_dir}/${name}.c)
    set(h_file ${out_dir}/${rel_dir}/${name}.h)
    add_custom_command(
      OUTPUT ${c_file} ${h_file}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
      COMMAND ${OPENMASTER_IDLC} -l c -b ${ARG_BASE_DIR} -I ${ARG_BASE_DIR} -o ${out_dir}
              ${ARG_BASE_DIR}/${rel}
      DEPENDS ${all_idl}
      COMMENT "idlc ${rel}"
      VERBATIM)
    list(APPEND sources ${c_file} ${h_file})
  endforeach()
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC ${out_dir})
  target_link_libraries(${target} PUBLIC CycloneDDS::ddsc)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)
endfunction()

# The IDL of every type OpenMaster publishes or subscribes to (msg/idl/).
set(OPENMASTER_IDL_FILES
  builtin_interfaces/msg/Time.idl
  std_msgs/msg/Header.idl
  geometry_msgs/msg/Point.idl
  geometry_msgs/msg/Quaternion.idl
  geometry_msgs/msg/Pose.idl
  geometry_msgs/msg/PoseStamped.idl
  sensor_msgs/msg/JointState.idl
  sensor_msgs/msg/Joy.idl
  crtk_msgs/msg/OperatingState.idl
  openmaster_msgs/msg/MasterState.idl
  openmaster_msgs/msg/FollowerState.idl)
