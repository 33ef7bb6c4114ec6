set(analysis_deps openmaster::core Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt)
if(TARGET openmaster_record)
  list(APPEND analysis_deps openmaster::record)
endif()
if(TARGET openmaster_dataset)
  list(APPEND analysis_deps openmaster::dataset)  # Parquet: imported reference datasets
endif()
openmaster_add_part(analysis DEPS ${analysis_deps})
