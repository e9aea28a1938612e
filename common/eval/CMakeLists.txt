add_library(lightbone_eval STATIC psb.cc)
target_include_directories(lightbone_eval PUBLIC ${PROJECT_SOURCE_DIR})
