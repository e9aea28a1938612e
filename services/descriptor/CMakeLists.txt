# lightbone-descriptor: handlers (library calls) + service (gRPC shell) + main.
add_library(lightbone_descriptor_service STATIC handlers.cc service.cc)
target_include_directories(lightbone_descriptor_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_descriptor_service
  PUBLIC lightbone_protos lightbone_server lightbone_grpc_status lightbone_status
         absl::status absl::statusor absl::synchronization absl::time
  PRIVATE lightbone_lfd lightbone_render lightbone_mesh absl::strings)

add_executable(lightbone-descriptor main.cc)
target_link_libraries(lightbone-descriptor PRIVATE lightbone_descriptor_service absl::flags
  absl::flags_parse absl::flags_usage absl::strings)
