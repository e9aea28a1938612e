# tests for lfd
lightbone_add_test(NAME lfd_cameras_test SRCS cameras_test.cc DEPS lightbone_lfd_match)
lightbone_add_test(NAME lfd_match_test SRCS match_test.cc DEPS lightbone_lfd_match)
lightbone_add_test(NAME lfd_features_test SRCS features_test.cc DEPS lightbone_lfd opencv_imgproc)
lightbone_add_test(NAME lfd_descriptor_test SRCS descriptor_test.cc
  DEPS lightbone_lfd lightbone_mesh lightbone_test_util opencv_imgproc opencv_imgcodecs)
lightbone_add_test(NAME lfd_depth_views_test SRCS depth_views_test.cc
  DEPS lightbone_lfd_depth_bench lightbone_lfd lightbone_mesh lightbone_test_util)
