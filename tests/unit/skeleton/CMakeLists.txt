# Unit tests of common/skeleton (exports, quality measures, RBF skeleton on CGAL meshes).
lightbone_add_test(NAME skeleton_export_test SRCS export_test.cc
  DEPS lightbone_skeleton lightbone_mesh lightbone_test_util nlohmann_json::nlohmann_json
       opencv_imgcodecs opencv_imgproc)
lightbone_add_test(NAME skeleton_quality_test SRCS quality_test.cc
  DEPS lightbone_skeleton lightbone_mesh lightbone_test_util)
lightbone_add_test(NAME rbf_skeleton_test SRCS rbf_skeleton_test.cc
  DEPS lightbone_skeleton lightbone_mesh lightbone_test_util)

# Tests of the Domain Connected Graph skeleton (helper "dcg").
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dcg_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dcg_tests.cmake)
endif()

# The skeleton signature and the combined re-ranking distance (signature.h).
lightbone_add_test(NAME skeleton_signature_test SRCS signature_test.cc
  DEPS lightbone_skeleton_signature lightbone_skeleton lightbone_mesh lightbone_test_util)
