# Datasets: Apache Parquet (reader and writer; the file metadata is Thrift, generated here from
# parquet.thrift with thrift-compiler), sessions exported as LeRobot datasets.
find_program(OPENMASTER_THRIFT thrift REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(THRIFT REQUIRED IMPORTED_TARGET thrift)
pkg_check_modules(SNAPPY REQUIRED IMPORTED_TARGET snappy)
find_package(ZLIB REQUIRED)

set(_gen ${CMAKE_CURRENT_BINARY_DIR}/thrift)
add_custom_command(
  OUTPUT ${_gen}/parquet_types.cpp ${_gen}/parquet_types.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND ${OPENMASTER_THRIFT} --gen cpp:no_skeleton -out ${_gen}
          ${CMAKE_CURRENT_SOURCE_DIR}/parquet.thrift
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parquet.thrift
  COMMENT "thrift: parquet.thrift → C++")
# The generated code is not ours: its own warnings flags, no -Werror.
add_library(openmaster_dataset_format STATIC ${_gen}/parquet_types.cpp)
target_include_directories(openmaster_dataset_format SYSTEM PUBLIC ${_gen})
target_link_libraries(openmaster_dataset_format PUBLIC PkgConfig::THRIFT)
set_target_properties(openmaster_dataset_format PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(openmaster_dataset_format PRIVATE -w)

openmaster_add_part(dataset DEPS openmaster::core openmaster::link openmaster::record
                    nlohmann_json::nlohmann_json fmt::fmt
                    PRIVATE_DEPS openmaster_dataset_format PkgConfig::SNAPPY ZLIB::ZLIB
                                 zstd::libzstd_shared)
