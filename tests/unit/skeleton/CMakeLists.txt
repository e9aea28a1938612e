# Unit tests of common/skeleton (exports, quality measures, RBF skeleton on CGAL meshes).

# Tests of the Domain Connected Graph skeleton (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg_tests.cmake)
endif()
