# benchmarks for index: search latency, shard start-up, bytes per model.
lightbone_add_bench(NAME lightbone-bench-index SRCS index_bench.cc
  DEPS lightbone_index benchmark::benchmark)
# CascadeIndex vs FlatIndex on real furniture-dev descriptors (replicated to 10k):
# one-thread latency, recall@10, stage rejection.
lightbone_add_bench(NAME lightbone-bench-cascade SRCS cascade_bench.cc
  DEPS lightbone_index lightbone_lfd lightbone_mesh lightbone_render benchmark::benchmark)
target_compile_definitions(lightbone-bench-cascade PRIVATE LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
