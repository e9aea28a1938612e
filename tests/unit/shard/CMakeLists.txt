# tests for shard: the service in process (real server, real RocksDB, generated stub).
lightbone_add_test(NAME shard_service_test SRCS shard_service_test.cc
  DEPS lightbone_shard_service lightbone_server)
# Real descriptors of CGAL meshes (needs lightbone_lfd: OSMesa, OpenCV).
lightbone_add_test(NAME shard_real_descriptors_test SRCS shard_real_descriptors_test.cc
  DEPS lightbone_shard_service lightbone_server lightbone_lfd lightbone_mesh lightbone_test_util)
