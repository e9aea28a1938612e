# lightbone-bench-meshopt: simplification speed and quality on a ~1 M-face mesh (Loop-
# subdivided armadillo), against CGAL's Garland-Heckbert edge collapse; progressive mesh
# encode/decode speed and size. Run by hand (see BENCHMARKS.md).
lightbone_add_bench(NAME lightbone-bench-meshopt SRCS meshopt_bench.cc cgal_collapse.cc
  DEPS lightbone_meshopt lightbone_mesh CGAL::CGAL Eigen3::Eigen absl::strings absl::str_format)
target_include_directories(lightbone-bench-meshopt PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(lightbone-bench-meshopt PRIVATE
  LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
