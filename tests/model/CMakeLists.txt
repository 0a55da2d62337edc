file(GLOB MVCNET_MODEL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(mvcnet_model_tests ${MVCNET_MODEL_TEST_SOURCES})
target_link_libraries(mvcnet_model_tests PRIVATE mvcnet GTest::gtest_main mvcnet_warnings)
target_compile_definitions(mvcnet_model_tests PRIVATE MVCNET_EXPORT_TOOL="$<TARGET_FILE:mvcnet-export>")
add_dependencies(mvcnet_model_tests mvcnet-export)
target_precompile_headers(mvcnet_model_tests PRIVATE <torch/torch.h> <gtest/gtest.h>)
include(GoogleTest)
gtest_discover_tests(mvcnet_model_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Exported models load and run in Python: a C++ step writes them with the expected
# outputs, the Python step checks them.
add_executable(mvcnet_export_fixture export_fixture.cpp)
target_link_libraries(mvcnet_export_fixture PRIVATE mvcnet mvcnet_warnings)
add_test(NAME python_export_fixture
         COMMAND mvcnet_export_fixture ${CMAKE_CURRENT_BINARY_DIR}/python_export)
set_tests_properties(python_export_fixture PROPERTIES FIXTURES_SETUP python_export)
add_test(NAME python_export_roundtrip
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_export.py
                 $<TARGET_FILE:mvcnet_ops> ${CMAKE_CURRENT_BINARY_DIR}/python_export)
set_tests_properties(python_export_roundtrip PROPERTIES FIXTURES_REQUIRED python_export)
