# lightbone_meshopt: quadric-error simplification (edge_collapse, simplify), progressive
# meshes (progressive), topology checks; the CGAL-backed parts (surface distance with an
# AABB tree, isotropic remeshing) are a separate static library so that CGAL's flags
# (-frounding-math) and compile cost stay out of the hot code.
add_library(lightbone_meshopt_cgal STATIC hausdorff.cc remesh.cc)
target_include_directories(lightbone_meshopt_cgal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_meshopt_cgal
  PUBLIC lightbone_mesh absl::status absl::statusor
  PRIVATE CGAL::CGAL absl::strings)

add_library(lightbone_meshopt STATIC edge_collapse.cc simplify.cc topology.cc progressive.cc
  mesh_write.cc)
target_include_directories(lightbone_meshopt PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_meshopt
  PUBLIC lightbone_meshopt_cgal lightbone_mesh lightbone_base absl::status absl::statusor
  PRIVATE absl::strings)
