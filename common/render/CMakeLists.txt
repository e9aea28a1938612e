# lightbone_render: OSMesa offscreen silhouettes and shaded thumbnails.
add_library(lightbone_render renderer.cc silhouette_raster.cc)
target_link_libraries(lightbone_render
  PUBLIC lightbone_mesh absl::status absl::statusor
  PRIVATE PkgConfig::OSMESA opencv_imgcodecs opencv_imgproc absl::strings)
