# benchmarks for lfd
lightbone_add_bench(NAME lightbone-lfd-eval SRCS lfd_eval.cc DEPS lightbone_lfd lightbone_eval)
