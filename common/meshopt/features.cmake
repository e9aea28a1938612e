# lightbone_surface_features: per-vertex curvature (Rusinkiewicz 2004), view-dependent
# silhouette edges and their rendered image (OpenCV), prong features (geodesic scale
# function + watershed of Wu et al.). No CGAL: cheap to build.
add_library(lightbone_surface_features curvature.cc silhouette.cc prongs.cc)
target_include_directories(lightbone_surface_features PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_surface_features
  PUBLIC lightbone_mesh Eigen3::Eigen absl::status absl::statusor
  PRIVATE absl::strings opencv_imgproc opencv_imgcodecs)
