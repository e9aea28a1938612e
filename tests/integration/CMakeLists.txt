# Integration tests: the real binaries on loopback, driven as a user would drive them
# (deploy/local/stack.sh + the `lightbone` CLI). Each is a bash script ending with
# "N passed, N failed"; ctest's summary closes the run. They need jq (install-deps.sh).

# A test helper that draws sketch PNGs (dark filled strokes on white).
add_executable(lightbone_it_draw_sketch draw_sketch.cc)
target_link_libraries(lightbone_it_draw_sketch PRIVATE opencv_imgcodecs opencv_imgproc opencv_core)
set_target_properties(lightbone_it_draw_sketch PROPERTIES
  OUTPUT_NAME draw_sketch RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin/tests)

find_program(LIGHTBONE_BASH bash REQUIRED)

# lightbone_add_integration(NAME script.sh [TIMEOUT s] [PROCESSORS n] [LABELS ...])
function(lightbone_add_integration name script)
  cmake_parse_arguments(I "" "TIMEOUT;PROCESSORS" "LABELS" ${ARGN})
  if(NOT I_TIMEOUT)
    set(I_TIMEOUT 600)
  endif()
  if(NOT I_PROCESSORS)
    set(I_PROCESSORS 2)
  endif()
  add_test(NAME ${name} COMMAND ${LIGHTBONE_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/${script})
  set_tests_properties(${name} PROPERTIES
    LABELS "integration;${I_LABELS}"
    TIMEOUT ${I_TIMEOUT}
    # The services are CPU-bound: give each stack both cores rather than overload them.
    PROCESSORS ${I_PROCESSORS}
    SKIP_RETURN_CODE 77
    ENVIRONMENT "LIGHTBONE_SOURCE_DIR=${PROJECT_SOURCE_DIR};LIGHTBONE_BIN=${CMAKE_BINARY_DIR}/bin;LIGHTBONE_TEST_TOOLS=${CMAKE_BINARY_DIR}/bin/tests")
endfunction()

lightbone_add_integration(integration.stack stack_test.sh TIMEOUT 900)
lightbone_add_integration(integration.bad_input bad_input_test.sh)
lightbone_add_integration(integration.durability durability_test.sh TIMEOUT 900)
lightbone_add_integration(integration.deploy_check deploy_check.sh PROCESSORS 1 LABELS deploy)
# ~2 minutes on 2 cores: ingests the 395 labelled furniture models.
lightbone_add_integration(integration.eval eval_test.sh TIMEOUT 1200 LABELS eval)
# ~1.5 minutes on 2 cores: half of the labelled furniture, three perturbed evals.
lightbone_add_integration(integration.robustness robustness_test.sh TIMEOUT 600 LABELS eval)
lightbone_add_integration(integration.reconstruct reconstruct_test.sh TIMEOUT 900)
lightbone_add_integration(integration.shape shape_test.sh TIMEOUT 900)
# Skeleton signatures at ingest and re-ranked searches (stack.sh up --skeletons).
lightbone_add_integration(integration.skeleton_search skeleton_search_test.sh TIMEOUT 600)
