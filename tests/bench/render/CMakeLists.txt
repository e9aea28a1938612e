lightbone_add_bench(NAME lightbone-bench-render SRCS render_bench.cc
  DEPS lightbone_render lightbone_mesh lightbone_test_util benchmark::benchmark)
