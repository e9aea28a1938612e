# benchmarks for lfd
lightbone_add_bench(NAME lightbone-lfd-eval SRCS lfd_eval.cc DEPS lightbone_lfd lightbone_eval)
lightbone_add_bench(NAME lightbone-bench-lfd SRCS lfd_bench.cc
  DEPS lightbone_lfd lightbone_mesh opencv_imgproc opencv_imgcodecs benchmark::benchmark)
target_compile_definitions(lightbone-bench-lfd PRIVATE LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# One-off generator of the frozen query-side orientations (common/lfd/query_orientations.cc).
lightbone_add_bench(NAME lightbone-lfd-query-orientations SRCS query_orientations_tool.cc
  DEPS lightbone_lfd_match)
# Depth-buffer statistics of the characteristic views, shared by the two studies below.
add_library(lightbone_lfd_depth_bench STATIC depth_views.cc)
target_link_libraries(lightbone_lfd_depth_bench PUBLIC lightbone_lfd lightbone_mesh)
# Offline robustness study: perturbed queries, query orientations, diagnosis.
lightbone_add_bench(NAME lightbone-lfd-robust SRCS lfd_robust.cc
  DEPS lightbone_lfd_depth_bench lightbone_lfd lightbone_eval lightbone_mesh opencv_imgproc)
# Offline k-fold cross-validated study of extra per-silhouette features and weightings.
lightbone_add_bench(NAME lightbone-lfd-features-cv SRCS lfd_features_cv.cc
  DEPS lightbone_lfd_depth_bench lightbone_lfd lightbone_eval lightbone_mesh opencv_imgproc)
# Study: surface roughness of clean and perturbed queries (common/mesh/roughness.h).
lightbone_add_bench(NAME lightbone-lfd-roughness SRCS lfd_roughness.cc
  DEPS lightbone_lfd lightbone_mesh opencv_imgproc)
