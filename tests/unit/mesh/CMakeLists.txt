lightbone_add_test(NAME mesh_test SRCS mesh_test.cc DEPS lightbone_mesh)
lightbone_add_test(NAME mesh_io_test SRCS mesh_io_test.cc
  DEPS lightbone_mesh lightbone_test_util absl::strings)
lightbone_add_test(NAME perturb_test SRCS perturb_test.cc
  DEPS lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME mesh_principal_frame_test SRCS principal_frame_test.cc
  DEPS lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME mesh_topology_test SRCS topology_test.cc
  DEPS lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME mesh_roughness_test SRCS roughness_test.cc
  DEPS lightbone_mesh lightbone_test_util)
