# lightbone-bench-skeleton: RBF skeleton per stage per CGAL mesh, beside CGAL's mean
# curvature flow skeleton, with the quality measures of common/skeleton/quality.h.

# The Domain Connected Graph benchmark (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg_bench.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg_bench.cmake)
endif()
