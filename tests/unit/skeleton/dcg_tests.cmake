# Tests of the Domain Connected Graph skeleton (helper "dcg"), on the CGAL meshes.
lightbone_add_test(NAME dcg_test SRCS dcg_test.cc
  DEPS lightbone_skeleton_dcg lightbone_skeleton lightbone_mesh lightbone_test_util
  TIMEOUT 120)
# The DCG skeleton's triangle BVH and mesh oracle against brute force and CGAL.
lightbone_add_test(NAME dcg_bvh_test SRCS dcg_bvh_test.cc
  DEPS lightbone_skeleton_dcg lightbone_skeleton lightbone_mesh lightbone_test_util
  TIMEOUT 120)
