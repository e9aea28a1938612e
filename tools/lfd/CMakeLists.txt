# One-off generator of the frozen light-field orientations in common/lfd/cameras.cc.
add_executable(lightbone-lfd-orientations lfd_orientations.cc)
target_link_libraries(lightbone-lfd-orientations PRIVATE lightbone_lfd_match)
