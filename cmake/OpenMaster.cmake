# Shared build helpers for OpenMaster's parts.

set(OPENMASTER_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(OPENMASTER_WERROR)
  list(APPEND OPENMASTER_WARNINGS -Werror)
endif()
# GCC 12 at -O3 reports -Wrestrict/-Warray-bounds/-Wstringop-overflow inside libstdc++'s own
# std::string and std::vector code for ordinary concatenations and inserts (false positives fixed
# in GCC 13). They only appear in Release builds; the -O2 -Werror test build keeps them on.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13
   AND CMAKE_BUILD_TYPE STREQUAL "Release")
  list(APPEND OPENMASTER_WARNINGS -Wno-restrict -Wno-array-bounds -Wno-stringop-overflow)
endif()

if(OPENMASTER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Compile flags of every OpenMaster target (not applied to generated or third-party code).
function(openmaster_target_defaults target)
  target_compile_options(${target} PRIVATE ${OPENMASTER_WARNINGS})
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# openmaster_add_part(<part> [DEPS <targets>...] [PRIVATE_DEPS <targets>...])
# Builds src/<part>/*.cpp into library openmaster_<part>, alias openmaster::<part>.
# Headers live beside their sources and are included as "part/header.hpp".
function(openmaster_add_part part)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(NOT sources)
    return()  # a part without sources yet is not built
  endif()
  add_library(openmaster_${part} STATIC ${sources})
  add_library(openmaster::${part} ALIAS openmaster_${part})
  target_include_directories(openmaster_${part} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(openmaster_${part} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(openmaster_${part} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  openmaster_target_defaults(openmaster_${part})
endfunction()

# openmaster_add_tests(<part> [DEPS <targets>...] [GROUPED <gtest patterns>...])
# Builds tests/<part>/*.cpp into test_<part>, registered with CTest per test case. Each GROUPED
# pattern (a --gtest_filter pattern such as "EveryBoundedKey/*", for parameterised suites with
# hundreds of cheap cases) runs as one CTest entry named after it instead: one sanitized process
# rather than one per case; gtest still reports every case, and any failing case fails the entry.
function(openmaster_add_tests part)
  cmake_parse_arguments(ARG "" "" "DEPS;GROUPED" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(NOT sources OR NOT TARGET openmaster_${part})
    return()
  endif()
  add_executable(test_${part} ${sources})
  target_link_libraries(test_${part} PRIVATE openmaster::${part} openmaster_test_support ${ARG_DEPS}
                        GTest::gtest GTest::gmock)
  target_compile_definitions(test_${part} PRIVATE
    OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    OPENMASTER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  openmaster_target_defaults(test_${part})
  set(filter "")
  if(ARG_GROUPED)
    list(JOIN ARG_GROUPED ":" grouped)
    set(filter TEST_FILTER "-${grouped}")
    foreach(pattern IN LISTS ARG_GROUPED)
      string(REPLACE "/*" "" name "${pattern}")
      string(REPLACE "*" "" name "${name}")
      add_test(NAME ${name} COMMAND test_${part} --gtest_filter=${pattern}
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      # A pattern that matches nothing must fail, not pass with zero cases run.
      set_tests_properties(${name} PROPERTIES TIMEOUT 600 FAIL_REGULAR_EXPRESSION "\\[  PASSED  \\] 0 tests")
    endforeach()
  endif()
  gtest_discover_tests(test_${part} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} ${filter}
                       DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()
