file(GLOB MVCNET_OPS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(mvcnet_ops_tests ${MVCNET_OPS_TEST_SOURCES})
target_link_libraries(mvcnet_ops_tests PRIVATE mvcnet_ops_registered GTest::gtest_main
                      mvcnet_warnings)
target_precompile_headers(mvcnet_ops_tests PRIVATE <torch/torch.h> <gtest/gtest.h>)
include(GoogleTest)
gtest_discover_tests(mvcnet_ops_tests DISCOVERY_TIMEOUT 60)

# The Debian interpreter is the one python3-torch is installed for (REFERENCE.md).
add_test(NAME python_ops_roundtrip
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops.py
                 $<TARGET_FILE:mvcnet_ops>)
