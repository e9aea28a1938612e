add_subdirectory(lfd)
add_subdirectory(index)
add_subdirectory(system)
add_subdirectory(render)
