# lightbone_topk: ranked hits and their merge, no dependencies (the gateway links it).
add_library(lightbone_topk STATIC topk.cc)
target_include_directories(lightbone_topk PUBLIC ${PROJECT_SOURCE_DIR})

# lightbone_index: the in-memory flat and cascade indexes, the RocksDB shard store, index rebuild.
add_library(lightbone_index STATIC flat_index.cc cascade_index.cc store.cc rebuild.cc)
target_include_directories(lightbone_index PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_index
  PUBLIC lightbone_base lightbone_topk lightbone_lfd_match absl::flat_hash_map absl::flat_hash_set absl::synchronization
         absl::status absl::statusor Threads::Threads
  PRIVATE RocksDB::rocksdb-shared absl::strings)
