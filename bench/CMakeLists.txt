# One Google Benchmark program per bench/bench_<name>.cpp, linking every part.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
if(NOT TARGET orocos_kdl::orocos_kdl)
  list(REMOVE_ITEM bench_sources ${CMAKE_CURRENT_SOURCE_DIR}/bench_model_kdl.cpp)
  message(STATUS "orocos-KDL not found: bench_model_kdl not built")
endif()
foreach(source IN LISTS bench_sources)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  foreach(part IN LISTS OPENMASTER_PARTS)
    target_link_libraries(${name} PRIVATE openmaster::${part})
  endforeach()
  target_link_libraries(${name} PRIVATE benchmark::benchmark Threads::Threads)
  if(TARGET mujoco::mujoco)
    target_link_libraries(${name} PRIVATE mujoco::mujoco)
  endif()
  target_compile_definitions(${name} PRIVATE OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  openmaster_target_defaults(${name})
endforeach()

# The console arm model against orocos-KDL: KDL's chain comes from the model oracle test's builder
# (tests/support/kdl_console_chain.hpp), the configurations from the model tests' helper.
if(TARGET bench_model_kdl)
  target_include_directories(bench_model_kdl PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(bench_model_kdl PRIVATE orocos_kdl::orocos_kdl urdfdom::urdfdom_model)
endif()

# The machine's own timer wake-up lateness (no Google Benchmark): the reference of the paced
# sessions' missed-deadline counts in scripts/bench.
add_executable(timer_jitter timer_jitter.cpp)
openmaster_target_defaults(timer_jitter)
