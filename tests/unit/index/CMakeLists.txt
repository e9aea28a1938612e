# tests for index
lightbone_add_test(NAME topk_test SRCS topk_test.cc DEPS lightbone_topk)
lightbone_add_test(NAME flat_index_test SRCS flat_index_test.cc DEPS lightbone_index)
lightbone_add_test(NAME store_test SRCS store_test.cc DEPS lightbone_index)
# Its own binary: the durability test forks before any RocksDB thread exists.
lightbone_add_test(NAME store_durability_test SRCS store_durability_test.cc
  DEPS lightbone_index)
lightbone_add_test(NAME cascade_index_test SRCS cascade_index_test.cc
  DEPS lightbone_index lightbone_lfd lightbone_mesh lightbone_render lightbone_shard_service
       lightbone_test_util)
