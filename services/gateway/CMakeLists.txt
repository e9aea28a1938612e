# lightbone-gateway: routing (pure) + fan-out (ShardClient over gRPC) + service + main.
add_library(lightbone_gateway_routing STATIC routing.cc)
target_include_directories(lightbone_gateway_routing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_gateway_routing PUBLIC absl::status absl::statusor
  PRIVATE absl::strings absl::str_format)

add_library(lightbone_gateway_service STATIC fanout.cc service.cc)
target_include_directories(lightbone_gateway_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_gateway_service
  PUBLIC lightbone_gateway_routing lightbone_protos lightbone_shape_proto lightbone_health_proto
         lightbone_server
         lightbone_grpc_status lightbone_status absl::synchronization absl::time
  PRIVATE lightbone_topk lightbone_skeleton_signature absl::strings absl::flat_hash_map)

add_executable(lightbone-gateway main.cc)
target_link_libraries(lightbone-gateway PRIVATE lightbone_gateway_service absl::flags
  absl::flags_parse absl::flags_usage absl::strings)
