# lightbone-bench-skeleton: RBF skeleton per stage per CGAL mesh, beside CGAL's mean
# curvature flow skeleton, with the quality measures of common/skeleton/quality.h.
# Another method joins the table by adding a source to this target that registers itself
# (bench_methods.h), e.g. in dcg_bench.cmake:
#   target_sources(lightbone-bench-skeleton PRIVATE dcg_bench_method.cc)
#   target_link_libraries(lightbone-bench-skeleton PRIVATE lightbone_skeleton_dcg)
lightbone_add_bench(NAME lightbone-bench-skeleton SRCS skeleton_bench.cc cgal_mcf_method.cc
  DEPS lightbone_skeleton lightbone_mesh lightbone_test_util CGAL::CGAL Eigen3::Eigen
       nlohmann_json::nlohmann_json absl::strings)
target_compile_definitions(lightbone-bench-skeleton PRIVATE CGAL_EIGEN3_ENABLED)

# The Domain Connected Graph benchmark (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg_bench.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg_bench.cmake)
endif()

# lightbone-bench-winding: the quality step's inside test on open meshes, hierarchical
# winding number against the brute force (winding_bench.cc). Not run by ctest.
lightbone_add_bench(NAME lightbone-bench-winding SRCS winding_bench.cc cgal_mcf_method.cc
  DEPS lightbone_skeleton lightbone_mesh lightbone_test_util CGAL::CGAL Eigen3::Eigen
       absl::strings)
target_compile_definitions(lightbone-bench-winding PRIVATE CGAL_EIGEN3_ENABLED)
if(TARGET lightbone_skeleton_dcg)
  target_sources(lightbone-bench-winding PRIVATE dcg_bench_method.cc)
  target_link_libraries(lightbone-bench-winding PRIVATE lightbone_skeleton_dcg)
endif()
