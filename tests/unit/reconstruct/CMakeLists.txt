lightbone_add_test(NAME reconstruct_registration_test SRCS registration_test.cc
  DEPS lightbone_reconstruct lightbone_test_util nlohmann_json::nlohmann_json TIMEOUT 120)
lightbone_add_test(NAME reconstruct_test SRCS reconstruct_test.cc
  DEPS lightbone_reconstruct lightbone_mesh lightbone_test_util nlohmann_json::nlohmann_json
       opencv_imgcodecs opencv_core TIMEOUT 120)
