# lightbone_lfd_match: cameras and descriptor distances only (no OpenCV, no OSMesa), for
# the index. lightbone_lfd: feature and descriptor extraction.
add_library(lightbone_lfd_match STATIC cameras.cc match.cc)
target_include_directories(lightbone_lfd_match PUBLIC ${PROJECT_SOURCE_DIR})

add_subdirectory(${PROJECT_SOURCE_DIR}/tools/lfd ${CMAKE_BINARY_DIR}/tools/lfd)
