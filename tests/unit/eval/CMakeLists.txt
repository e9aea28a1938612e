lightbone_add_test(NAME psb_test SRCS psb_test.cc DEPS lightbone_eval)
