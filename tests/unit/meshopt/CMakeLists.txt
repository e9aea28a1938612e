# common/meshopt (simplification, progressive meshes, topology, distance, remeshing) on the
# CGAL sample meshes, and the reconstruction service's handlers and in-process server.
lightbone_add_test(NAME meshopt_simplify_test SRCS simplify_test.cc
  DEPS lightbone_meshopt lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME meshopt_progressive_test SRCS progressive_test.cc
  DEPS lightbone_meshopt lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME meshopt_geometry_test SRCS geometry_test.cc
  DEPS lightbone_meshopt lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME reconstruct_service_test SRCS service_test.cc
  DEPS lightbone_reconstruct_service lightbone_meshopt lightbone_mesh lightbone_server
       lightbone_test_util)
