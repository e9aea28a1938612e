# lightbone-bench-retrieval: catalogues of 10k..1M models grown from real LightField
# descriptors, searched in-process (flat and cascade) and through real lightbone-shard /
# lightbone-gateway processes on loopback. Never run by ctest (see retrieval_bench.cc).
lightbone_add_bench(NAME lightbone-bench-retrieval SRCS retrieval_bench.cc catalogue.cc
  DEPS lightbone_index lightbone_lfd lightbone_lfd_match lightbone_mesh lightbone_render
       lightbone_gateway_routing lightbone_protos lightbone_health_proto gRPC::grpc++
       nlohmann_json::nlohmann_json absl::flags absl::flags_parse absl::strings
       absl::str_format Threads::Threads)
target_compile_definitions(lightbone-bench-retrieval PRIVATE
  LIGHTBONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
