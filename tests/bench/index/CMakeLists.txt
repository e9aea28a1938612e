# benchmarks for index: search latency, shard start-up, bytes per model.
lightbone_add_bench(NAME lightbone-bench-index SRCS index_bench.cc
  DEPS lightbone_index benchmark::benchmark)
# CascadeIndex against exhaustive matching on catalogues grown from real descriptors
# (furniture-dev + CGAL meshes + transformed re-extractions): one-thread latency,
# recall@k, drop rate, per-stage rejection, sketches; --json.
lightbone_add_bench(NAME lightbone-bench-cascade SRCS cascade_bench.cc
  DEPS lightbone_index lightbone_lfd lightbone_mesh lightbone_render)
target_compile_definitions(lightbone-bench-cascade PRIVATE LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
