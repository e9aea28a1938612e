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
