# Unit tests of lightbone_surface_features (common/meshopt curvature, silhouette, prongs).
lightbone_add_test(NAME surface_features_test
  SRCS curvature_test.cc silhouette_test.cc prongs_test.cc
  DEPS lightbone_surface_features lightbone_mesh lightbone_test_util opencv_imgcodecs
  TIMEOUT 120)
