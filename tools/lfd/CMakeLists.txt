# One-off generator of the frozen light-field orientations in common/lfd/cameras.cc.
add_executable(lightbone-lfd-orientations lfd_orientations.cc)
target_link_libraries(lightbone-lfd-orientations PRIVATE lightbone_lfd_match)

# Measures the feature quantization scales on non-evaluation meshes (CGAL samples).
add_executable(lightbone-lfd-scales lfd_scales.cc)
target_link_libraries(lightbone-lfd-scales PRIVATE lightbone_lfd)
