# common/meshopt: mesh optimization (simplification, progressive meshes: lightbone-reconstruct)
# and surface features (curvature, silhouette edges: lightbone-shape). Two libraries, so
# that each service links only what it uses.

# lightbone_meshopt: quadric-error simplification, remeshing, progressive meshes.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/simplify.cc)
  include(${CMAKE_CURRENT_SOURCE_DIR}/meshopt.cmake)
endif()

# lightbone_surface_features: curvature, silhouette edges, prongs.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/curvature.cc)
  include(${CMAKE_CURRENT_SOURCE_DIR}/features.cmake)
endif()
