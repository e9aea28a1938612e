# lightbone-shape: handlers (library calls) + service (gRPC shell) + main.
add_library(lightbone_shape_service STATIC handlers.cc service.cc)
target_include_directories(lightbone_shape_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_shape_service
  PUBLIC lightbone_shape_proto lightbone_server lightbone_grpc_status lightbone_status
         absl::status absl::statusor
  PRIVATE lightbone_implicit lightbone_mesh absl::strings)
# The skeleton and surface-feature libraries are wired when their targets exist.
if(TARGET lightbone_skeleton)
  target_link_libraries(lightbone_shape_service PRIVATE lightbone_skeleton lightbone_skeleton_signature)
  target_compile_definitions(lightbone_shape_service PRIVATE LIGHTBONE_SHAPE_HAS_SKELETON)
endif()
if(TARGET lightbone_skeleton_dcg)
  target_link_libraries(lightbone_shape_service PRIVATE lightbone_skeleton_dcg)
  target_compile_definitions(lightbone_shape_service PRIVATE LIGHTBONE_SHAPE_HAS_DCG)
endif()
if(TARGET lightbone_surface_features)
  target_link_libraries(lightbone_shape_service PRIVATE lightbone_surface_features)
  target_compile_definitions(lightbone_shape_service PRIVATE LIGHTBONE_SHAPE_HAS_FEATURES)
endif()

add_executable(lightbone-shape main.cc)
target_link_libraries(lightbone-shape PRIVATE lightbone_shape_service absl::flags
  absl::flags_parse absl::flags_usage)
