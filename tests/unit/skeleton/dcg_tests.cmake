# Tests of the Domain Connected Graph skeleton (helper "dcg"), on the CGAL meshes.
lightbone_add_test(NAME dcg_test SRCS dcg_test.cc
  DEPS lightbone_skeleton_dcg lightbone_skeleton lightbone_mesh lightbone_test_util
  TIMEOUT 120)
