# Descriptor service: handlers on real meshes and bad input; the service in-process.
lightbone_add_test(NAME descriptor_service_test SRCS descriptor_test.cc
  DEPS lightbone_descriptor_service lightbone_mesh lightbone_lfd lightbone_server
       lightbone_test_util opencv_imgcodecs opencv_imgproc opencv_core)
