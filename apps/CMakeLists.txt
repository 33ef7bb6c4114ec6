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
