# lightbone-bench-dcg: Domain Connected Graph skeleton per stage per CGAL mesh, with the
# quality measures (see dcg_bench.cc). Not run by ctest.
lightbone_add_bench(NAME lightbone-bench-dcg SRCS dcg_bench.cc
  DEPS lightbone_skeleton_dcg lightbone_skeleton lightbone_mesh lightbone_test_util)

# The same method inside lightbone-bench-skeleton (--methods rbf,cgal_mcf,dcg).
target_sources(lightbone-bench-skeleton PRIVATE dcg_bench_method.cc)
target_link_libraries(lightbone-bench-skeleton PRIVATE lightbone_skeleton_dcg)

# lightbone-skeleton-retrieval: does a skeleton signature help the LightField retrieval
# of a labelled catalogue (skeleton_retrieval.cc)? Not run by ctest.
lightbone_add_bench(NAME lightbone-skeleton-retrieval SRCS skeleton_retrieval.cc
  DEPS lightbone_skeleton_signature lightbone_skeleton_dcg lightbone_skeleton lightbone_lfd lightbone_eval lightbone_render
       lightbone_mesh)
