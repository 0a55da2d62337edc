mvcnet_test_suite(mvcnet_ops_tests mvcnet_ops_registered mvcnet_cpu_features)
# The whole suite once more with CPU tensors on the composite path (the implementation
# every other device runs): its analytic cases, gradchecks, ATen comparisons and
# bad-input errors then check that path too.
gtest_discover_tests(mvcnet_ops_tests TEST_PREFIX composite_on_cpu. DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 900 ENVIRONMENT MVCNET_OPS_COMPOSITE=1)

if(MVCNET_PYTHON)
  add_test(NAME python_ops_roundtrip
           COMMAND ${MVCNET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops.py
                   $<TARGET_FILE:mvcnet_ops>)
  set_tests_properties(python_ops_roundtrip PROPERTIES ENVIRONMENT "${MVCNET_PYTHON_TEST_ENV}")
endif()
