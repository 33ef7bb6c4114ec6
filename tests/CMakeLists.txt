# Test support: allocation guard and helpers shared by every suite.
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
