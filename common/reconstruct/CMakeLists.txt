# lightbone_reconstruct: scan loading, registration, TSDF / Poisson integration, checks.
# CGAL only in mesh_tools.cc and poisson.cc; marching tetrahedra from lightbone_implicit.
add_library(lightbone_reconstruct
  scan_io.cc kdtree.cc registration.cc tsdf.cc reconstruct.cc mesh_tools.cc poisson.cc)
target_include_directories(lightbone_reconstruct PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_reconstruct
  PUBLIC lightbone_mesh lightbone_implicit Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE CGAL::CGAL opencv_imgcodecs opencv_core nlohmann_json::nlohmann_json)
target_compile_definitions(lightbone_reconstruct PRIVATE CGAL_EIGEN3_ENABLED)
