# lightbone_lfd_match: cameras and descriptor distances only (no OpenCV, no OSMesa), for
# the index. lightbone_lfd: feature and descriptor extraction.
add_library(lightbone_lfd_match STATIC cameras.cc match.cc)
target_include_directories(lightbone_lfd_match PUBLIC ${PROJECT_SOURCE_DIR})

add_subdirectory(${PROJECT_SOURCE_DIR}/tools/lfd ${CMAKE_BINARY_DIR}/tools/lfd)

add_library(lightbone_lfd STATIC features.cc descriptor.cc depth.cc query_orientations.cc)
target_link_libraries(lightbone_lfd
  PUBLIC lightbone_lfd_match lightbone_render lightbone_mesh absl::status absl::statusor
  PRIVATE opencv_imgproc opencv_imgcodecs absl::strings Eigen3::Eigen)
