# lightbone_mesh: TriangleMesh, validation, normalization, loading through assimp.
add_library(lightbone_mesh mesh.cc mesh_io.cc ply_reader.cc perturb.cc principal_frame.cc roughness.cc topology.cc)
target_sources(lightbone_mesh PRIVATE ply_writer.cc)
target_include_directories(lightbone_mesh PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_mesh
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE assimp::assimp Eigen3::Eigen absl::flat_hash_map absl::hash)
