# Debian's libopencv-{core,imgproc,imgcodecs}-dev ship the libraries and headers but not
# OpenCVConfig.cmake (only the full libopencv-dev, twice the install, does). Lightbone
# needs just these three modules, so it defines the imported targets itself.
find_path(LIGHTBONE_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs)
  find_library(LIGHTBONE_OPENCV_${module} opencv_${module} REQUIRED)
  add_library(opencv_${module} SHARED IMPORTED)
  set_target_properties(opencv_${module} PROPERTIES
    IMPORTED_LOCATION ${LIGHTBONE_OPENCV_${module}}
    INTERFACE_INCLUDE_DIRECTORIES ${LIGHTBONE_OPENCV_INCLUDE})
endforeach()
set_property(TARGET opencv_imgproc PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
set_property(TARGET opencv_imgcodecs PROPERTY INTERFACE_LINK_LIBRARIES opencv_imgproc opencv_core)
