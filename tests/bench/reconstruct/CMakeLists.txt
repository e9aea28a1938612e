# lightbone-bench-reconstruct: the full pipeline on the shared armadillo scans.
lightbone_add_bench(NAME lightbone-bench-reconstruct SRCS reconstruct_bench.cc
  DEPS lightbone_reconstruct lightbone_mesh nlohmann_json::nlohmann_json)
target_compile_definitions(lightbone-bench-reconstruct PRIVATE
  LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
