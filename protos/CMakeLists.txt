# The wire contract compiled once into lightbone_protos (messages + gRPC stubs), plus the
# standard gRPC health protocol's stubs for clients that probe health.
add_library(lightbone_protos STATIC
  lightbone/v1/common.proto
  lightbone/v1/descriptor.proto
  lightbone/v1/shard.proto
  lightbone/v1/gateway.proto)
target_link_libraries(lightbone_protos PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(lightbone_protos PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET lightbone_protos LANGUAGE cpp)
protobuf_generate(TARGET lightbone_protos LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=\$<TARGET_FILE:gRPC::grpc_cpp_plugin>")

# grpc.health.v1 lives outside the tree: generate it by hand (protobuf_generate would
# get the output path wrong for it).
set(HEALTH_DIR /usr/share/grpc-proto)
set(HEALTH_OUT ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1)
add_custom_command(
  OUTPUT ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.pb.h
         ${HEALTH_OUT}/health.grpc.pb.cc ${HEALTH_OUT}/health.grpc.pb.h
  COMMAND protobuf::protoc -I${HEALTH_DIR}
          --cpp_out=${CMAKE_CURRENT_BINARY_DIR} --grpc_out=${CMAKE_CURRENT_BINARY_DIR}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          ${HEALTH_DIR}/grpc/health/v1/health.proto
  DEPENDS ${HEALTH_DIR}/grpc/health/v1/health.proto
  COMMENT "Generating grpc.health.v1 stubs")
add_library(lightbone_health_proto STATIC
  ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.grpc.pb.cc)
target_link_libraries(lightbone_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(lightbone_health_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

# One stub library per further service, so that editing one contract rebuilds only its users.
foreach(service shape reconstruct)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/lightbone/v1/${service}.proto)
    add_library(lightbone_${service}_proto STATIC lightbone/v1/${service}.proto)
    target_link_libraries(lightbone_${service}_proto PUBLIC lightbone_protos)
    protobuf_generate(TARGET lightbone_${service}_proto LANGUAGE cpp)
    protobuf_generate(TARGET lightbone_${service}_proto LANGUAGE grpc
      GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
      PLUGIN "protoc-gen-grpc=\$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
  endif()
endforeach()
