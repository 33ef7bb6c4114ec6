# Test support: allocation guard and helpers shared by every suite.
# In the sanitized build the test sources compile at -O1 (the code under test, src/, stays at the
# build's -O2): they are over half of the tree's compile time (1607 of 2810 CPU-s in a clean build
# on 2 cores), and -O1 takes a third off it (endpoint_session_test.cpp: 30.6 s at -O2, 20.6 s).
if(OPENMASTER_SANITIZE)
  add_compile_options(-O1)
endif()
add_library(openmaster_test_support STATIC support/alloc_guard.cpp support/gtest_main.cpp)
target_include_directories(openmaster_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(openmaster_test_support PUBLIC GTest::gtest)
openmaster_target_defaults(openmaster_test_support)

foreach(part IN LISTS OPENMASTER_PARTS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
add_subdirectory(apps)
# Bounded libFuzzer runs of every decoder (fuzz.<target>, clang; see fuzz/CMakeLists.txt).
add_subdirectory(${PROJECT_SOURCE_DIR}/fuzz ${PROJECT_BINARY_DIR}/fuzz)
# The harness itself (issue 19, tests/harness): with Chromium, node, the npm packages or the built
# page taken away in turn, the tests that need it fail naming it; the skip count `make test`
# prints counts and names every test that did not run and fails CI on any.
add_test(NAME harness.ctest_skips COMMAND ${PROJECT_SOURCE_DIR}/tests/harness/ctest_skips_test.sh)
if(TARGET test_live AND TARGET test_apps AND TARGET test_record)
  add_test(NAME harness.missing_tools
           COMMAND ${PROJECT_SOURCE_DIR}/tests/harness/missing_tools.sh $<TARGET_FILE:test_live>
                   $<TARGET_FILE:test_apps> $<TARGET_FILE:test_record> ${PROJECT_SOURCE_DIR})
  # Every test it runs fails at its first check (no session starts): no lock needed.
  set_tests_properties(harness.missing_tools PROPERTIES TIMEOUT 300)
endif()
