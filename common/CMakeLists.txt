add_subdirectory(base)
add_subdirectory(service)
add_subdirectory(mesh)
add_subdirectory(render)
add_subdirectory(lfd)
add_subdirectory(index)
add_subdirectory(eval)

# Modules of the shape and reconstruction services.
foreach(module implicit skeleton meshopt reconstruct)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
