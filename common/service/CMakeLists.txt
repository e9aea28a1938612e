# absl::Status <-> grpc::Status, the status macros, and the server plumbing.
add_library(lightbone_status INTERFACE)
target_include_directories(lightbone_status INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_status INTERFACE absl::status absl::statusor)

add_library(lightbone_grpc_status STATIC grpc_status.cc)
target_link_libraries(lightbone_grpc_status PUBLIC lightbone_status gRPC::grpc++)

add_library(lightbone_server STATIC server.cc)
target_link_libraries(lightbone_server
  PUBLIC lightbone_grpc_status gRPC::grpc++ absl::flags
  PRIVATE gRPC::grpc++_reflection absl::strings absl::str_format absl::time
          nlohmann_json::nlohmann_json)
