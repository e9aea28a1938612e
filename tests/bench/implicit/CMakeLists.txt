lightbone_add_bench(NAME lightbone-bench-implicit SRCS implicit_bench.cc
  DEPS lightbone_implicit lightbone_mesh CGAL::CGAL absl::strings)
target_include_directories(lightbone-bench-implicit PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(lightbone-bench-implicit PRIVATE
  LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
