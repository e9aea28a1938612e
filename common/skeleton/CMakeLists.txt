# lightbone_skeleton: skeleton types, exports (JSON, Maya ASCII, OBJ, PNG), quality measures
# (Appendix B error, inside fraction, cycles vs genus) and the RBF skeleton of Ma et al.
# CGAL (AABB tree, Side_of_triangle_mesh) is confined to mesh_query.cc.
# dcg_bvh.cc: the triangle BVH of the DCG's queries, also the RBF skeleton's closest points.
add_library(lightbone_skeleton export.cc quality.cc mesh_query.cc rbf_skeleton.cc snake.cc dcg_bvh.cc
            winding_number.cc)
target_include_directories(lightbone_skeleton PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_skeleton
  PUBLIC lightbone_mesh lightbone_implicit Eigen3::Eigen absl::status absl::statusor
  PRIVATE lightbone_surface_features CGAL::CGAL nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc
          absl::strings absl::str_format Threads::Threads)
target_compile_options(lightbone_skeleton PRIVATE -O3 -fno-math-errno)

# The Domain Connected Graph skeleton (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg.cmake)
endif()
# The winding number's near-field loop (FastAtan2's selects) vectorizes only when the
# compiler may evaluate both sides of a select (no floating-point trap is ever enabled)
# and may assume the default rounding (CGAL's -frounding-math is for its interval
# arithmetic; this file uses no CGAL).
set_source_files_properties(winding_number.cc PROPERTIES COMPILE_OPTIONS
                            "-fno-trapping-math;-fno-rounding-math")

# lightbone_skeleton_signature: the skeleton signature stored with each model and the
# combined LightField + skeleton re-ranking (signature.h). No CGAL: the gateway links it.
add_library(lightbone_skeleton_signature signature.cc)
target_include_directories(lightbone_skeleton_signature PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_skeleton_signature
  PUBLIC lightbone_mesh Eigen3::Eigen absl::status absl::statusor absl::span
  PRIVATE absl::strings)
