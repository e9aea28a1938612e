# benchmarks for index: search latency, shard start-up, bytes per model.
lightbone_add_bench(NAME lightbone-bench-index SRCS index_bench.cc
  DEPS lightbone_index benchmark::benchmark)
