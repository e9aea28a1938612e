# tests for shard: the service in process (real server, real RocksDB, generated stub).
lightbone_add_test(NAME shard_service_test SRCS shard_service_test.cc
  DEPS lightbone_shard_service lightbone_server)
