# lightbone_shard_service: handlers + the gRPC service (tests link it);
# lightbone-shard: the server binary.
add_library(lightbone_shard_service STATIC handlers.cc service.cc)
target_include_directories(lightbone_shard_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_shard_service
  PUBLIC lightbone_index lightbone_protos lightbone_status gRPC::grpc++
  PRIVATE lightbone_server lightbone_grpc_status lightbone_skeleton_signature absl::strings)

add_executable(lightbone-shard main.cc)
target_link_libraries(lightbone-shard PRIVATE lightbone_shard_service lightbone_server
  absl::flags absl::flags_parse absl::flags_usage absl::flags_usage_internal absl::strings)
