mvcnet_test_suite(mvcnet_ops_tests mvcnet_ops_registered mvcnet_cpu_features)
# The whole suite once more with CPU tensors on the composite path (the implementation
# every other device runs): its analytic cases, gradchecks, ATen comparisons and
# bad-input errors then check that path too. Left out: the tests that choose their
# paths themselves (MVCNET_SKIP_UNDER_COMPOSITE_SWITCH in every_path.h; they skip there):
# keep this list and those tests in step.
string(CONCAT MVCNET_OPS_PATH_CHOOSING_TESTS
       "ChannelsLast.*:DegenerateSizes.*:SimdPaths.*:*/Composite.*"
       ":CompositeOps.StochasticLabelPoolGivesTheKernelsLabelsForEverySeed"
       ":CompositeOps.EmptyBatchesAndNonContiguousInputs")
gtest_discover_tests(mvcnet_ops_tests TEST_PREFIX composite_on_cpu. DISCOVERY_TIMEOUT 60
                     TEST_FILTER "-${MVCNET_OPS_PATH_CHOOSING_TESTS}"
                     PROPERTIES TIMEOUT 900 ENVIRONMENT MVCNET_OPS_COMPOSITE=1)
# One process checks that every test left out does skip there (none passes: a test
# that stopped skipping would otherwise silently miss the composite run).
add_test(NAME composite_on_cpu.PathChoosingTestsSkip
         COMMAND mvcnet_ops_tests "--gtest_filter=${MVCNET_OPS_PATH_CHOOSING_TESTS}")
set_tests_properties(composite_on_cpu.PathChoosingTestsSkip PROPERTIES
                     ENVIRONMENT MVCNET_OPS_COMPOSITE=1 TIMEOUT 900
                     FAIL_REGULAR_EXPRESSION "\\[       OK \\]")

if(MVCNET_PYTHON)
  add_test(NAME python_ops_roundtrip
           COMMAND ${MVCNET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops.py
                   $<TARGET_FILE:mvcnet_ops>)
  set_tests_properties(python_ops_roundtrip PROPERTIES ENVIRONMENT "${MVCNET_PYTHON_TEST_ENV}")
  # The pip package, built from ops/ alone against the interpreter's torch (the
  # standalone ops build): about 2 minutes of compiling on 2 cores. Not under
  # sanitizers (the package is built without them).
  if(NOT MVCNET_SANITIZE)
    add_test(NAME python_ops_package
             COMMAND ${MVCNET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops_package.py
                     ${PROJECT_SOURCE_DIR}/ops ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops.py)
    set_tests_properties(python_ops_package PROPERTIES TIMEOUT 1200)
  endif()
endif()

# The CUDA kernels (ops/src/cuda/) type-checked by the host compiler on this CUDA-less
# machine (scripts/check_cuda_sources.sh: launches as calls, tests/cuda_shim/ for CUDA's
# headers), so that they keep compiling against the shared math and the op schemas. What
# they compute is checked on a GPU only (scripts/gpu_check.sh).
find_program(MVCNET_BASH bash)
if(MVCNET_BASH AND NOT MVCNET_SANITIZE)
  add_test(NAME cuda_sources_typecheck
           COMMAND ${MVCNET_BASH} ${PROJECT_SOURCE_DIR}/scripts/check_cuda_sources.sh)
  set_tests_properties(cuda_sources_typecheck PROPERTIES TIMEOUT 600)
endif()
