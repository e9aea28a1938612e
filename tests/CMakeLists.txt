# Test helpers see the tree and the build output through compile definitions.
add_library(lightbone_test_util INTERFACE)
target_include_directories(lightbone_test_util INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(lightbone_test_util INTERFACE
  LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LIGHTBONE_BINARY_DIR="${PROJECT_BINARY_DIR}")

add_subdirectory(unit)
add_subdirectory(integration)
if(LIGHTBONE_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
