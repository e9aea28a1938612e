# lightbone-reconstruct: handlers (library calls) + service (gRPC shell) + main. The
# Reconstruct RPC needs common/reconstruct (lightbone_reconstruct); without it the RPC
# answers UNIMPLEMENTED and the rest of the service works.
add_library(lightbone_reconstruct_service STATIC handlers.cc service.cc)
target_include_directories(lightbone_reconstruct_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_reconstruct_service
  PUBLIC lightbone_reconstruct_proto lightbone_server lightbone_grpc_status lightbone_status
         absl::status absl::statusor
  PRIVATE lightbone_meshopt lightbone_mesh absl::strings absl::str_format)
if(TARGET lightbone_reconstruct)
  target_link_libraries(lightbone_reconstruct_service PRIVATE lightbone_reconstruct)
  target_compile_definitions(lightbone_reconstruct_service PRIVATE LIGHTBONE_WITH_RECONSTRUCT)
endif()

add_executable(lightbone-reconstruct main.cc)
target_link_libraries(lightbone-reconstruct PRIVATE lightbone_reconstruct_service absl::flags
  absl::flags_parse absl::flags_usage)

# The CLI's reconstruct commands (clients/cli/reconstruct_commands.cc, linked with
# lightbone_reconstruct_proto) decode and write meshes with common/meshopt: whoever links
# the reconstruct stubs also gets the progressive decoder and the mesh writer.
target_link_libraries(lightbone_reconstruct_proto INTERFACE lightbone_meshopt)
