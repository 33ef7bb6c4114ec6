# The `openmaster` CLI: one thin file per subcommand (apps/openmaster/cmd_*.cpp), each registering
# itself with the command registry; main.cpp only parses and dispatches.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openmaster/*.cpp)
add_executable(openmaster ${app_sources})
target_include_directories(openmaster PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
foreach(part IN LISTS OPENMASTER_PARTS)
  target_link_libraries(openmaster PRIVATE openmaster::${part})
endforeach()
target_link_libraries(openmaster PRIVATE CLI11::CLI11 fmt::fmt)
target_compile_definitions(openmaster PRIVATE
  OPENMASTER_VERSION="${PROJECT_VERSION}"
  OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
openmaster_target_defaults(openmaster)
# Compiled eight files to a unit: every command includes CLI11 2.1, whose header emits ~0.7 MB of
# code (its validators and virtual members) into each unit that includes it. In the sanitized
# build the 16 files took 549 CPU-s one by one and 231 CPU-s as two units. Each command's
# internals live in a namespace of its own, so the files combine as they are;
# OPENMASTER_UNITY_APP=OFF compiles them one by one.
option(OPENMASTER_UNITY_APP "Compile the openmaster CLI's sources several to a unit" ON)
if(OPENMASTER_UNITY_APP)
  set_target_properties(openmaster PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
endif()
# The sanitized build compiles the commands at -O1: their loops call into the parts (src/, -O2);
# what is compiled here is set-up, reports and CLI11 (a third less compile time than at -O2).
if(OPENMASTER_SANITIZE)
  target_compile_options(openmaster PRIVATE -O1)
endif()
