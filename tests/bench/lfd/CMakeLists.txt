# benchmarks for lfd
lightbone_add_bench(NAME lightbone-lfd-eval SRCS lfd_eval.cc DEPS lightbone_lfd lightbone_eval)
lightbone_add_bench(NAME lightbone-bench-lfd SRCS lfd_bench.cc
  DEPS lightbone_lfd lightbone_mesh opencv_imgproc opencv_imgcodecs benchmark::benchmark)
target_compile_definitions(lightbone-bench-lfd PRIVATE LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
