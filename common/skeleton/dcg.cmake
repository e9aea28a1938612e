# lightbone_skeleton_dcg: the Domain Connected Graph skeleton of Wu et al. (dcg.h). The
# CGAL parts (AABB tree + inside test, Delaunay poles) are two translation units of their
# own; the pipeline (dcg.cc) sees no CGAL header.
add_library(lightbone_skeleton_dcg dcg.cc dcg_oracle.cc dcg_voronoi.cc)  # dcg_bvh.cc: in lightbone_skeleton
target_include_directories(lightbone_skeleton_dcg PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_skeleton_dcg
  PUBLIC lightbone_skeleton lightbone_mesh Eigen3::Eigen absl::status absl::statusor
  PRIVATE lightbone_base lightbone_surface_features CGAL::CGAL absl::strings)
