# CLI: TSV/labels, eval scoring, output shapes, ingest file walking.
lightbone_add_test(NAME cli_test SRCS cli_test.cc DEPS lightbone_cli_lib lightbone_test_util)
