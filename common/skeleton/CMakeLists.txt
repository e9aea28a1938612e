# lightbone_skeleton: skeleton types, exports (JSON, Maya ASCII, OBJ, PNG), quality measures
# (Appendix B error, inside fraction, cycles vs genus) and the RBF skeleton of Ma et al.
# The exports and measures build now; the RBF skeleton joins once lightbone_implicit exists.
add_library(lightbone_skeleton INTERFACE)
target_include_directories(lightbone_skeleton INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_skeleton INTERFACE lightbone_mesh Eigen3::Eigen
  absl::status absl::statusor)

# The Domain Connected Graph skeleton (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg.cmake)
endif()
