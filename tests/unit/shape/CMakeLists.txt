# The shape service in-process on loopback: fit, evaluate, skeleton, features, errors.
lightbone_add_test(NAME shape_service_test SRCS shape_service_test.cc
  DEPS lightbone_shape_service lightbone_shape_proto lightbone_implicit lightbone_mesh
       lightbone_server lightbone_test_util)
