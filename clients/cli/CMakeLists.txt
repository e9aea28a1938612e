# lightbone CLI: a small gRPC-free library (TSV, eval scoring, output shapes, progress)
# tested in tests/unit/cli, and the command itself.
add_library(lightbone_cli_lib STATIC tsv.cc eval.cc output.cc progress.cc)
target_include_directories(lightbone_cli_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_cli_lib
  PUBLIC lightbone_eval nlohmann_json::nlohmann_json absl::status absl::statusor
  PRIVATE absl::strings absl::str_format absl::flat_hash_map)

add_executable(lightbone main.cc client_common.cc)
target_link_libraries(lightbone PRIVATE lightbone_cli_lib lightbone_protos lightbone_health_proto
  lightbone_mesh CLI11::CLI11 gRPC::grpc++ absl::strings absl::str_format absl::time)

# Command groups of the shape and reconstruction services, each in its own file.
target_sources(lightbone PRIVATE shape_commands.cc reconstruct_commands.cc)
target_link_libraries(lightbone PRIVATE lightbone_shape_proto lightbone_reconstruct_proto)
