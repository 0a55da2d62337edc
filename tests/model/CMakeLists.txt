mvcnet_test_suite(mvcnet_model_tests mvcnet_model mvcnet_fusion)
target_compile_definitions(mvcnet_model_tests PRIVATE MVCNET_EXPORT_TOOL="$<TARGET_FILE:mvcnet-export>")
add_dependencies(mvcnet_model_tests mvcnet-export)

# Exported models load and run in Python: a C++ step writes them with the expected
# outputs, the Python step checks them.
add_executable(mvcnet_export_fixture export_fixture.cpp)
target_link_libraries(mvcnet_export_fixture PRIVATE mvcnet_model mvcnet_fusion mvcnet_warnings)
add_test(NAME python_export_fixture
         COMMAND mvcnet_export_fixture ${CMAKE_CURRENT_BINARY_DIR}/python_export)
set_tests_properties(python_export_fixture PROPERTIES FIXTURES_SETUP python_export)
if(MVCNET_PYTHON)
  add_test(NAME python_export_roundtrip
           COMMAND ${MVCNET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_export.py
                   $<TARGET_FILE:mvcnet_ops> ${CMAKE_CURRENT_BINARY_DIR}/python_export)
  set_tests_properties(python_export_roundtrip PROPERTIES FIXTURES_REQUIRED python_export
                       ENVIRONMENT "${MVCNET_PYTHON_TEST_ENV}")
  # The same models moved with .to() and run on the composite ops, the path a GPU runs:
  # forward and fuse still match the C++ modules (computed with the CPU kernels).
  add_test(NAME python_export_roundtrip_composite
           COMMAND ${MVCNET_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_export.py
                   $<TARGET_FILE:mvcnet_ops> ${CMAKE_CURRENT_BINARY_DIR}/python_export)
  set_tests_properties(python_export_roundtrip_composite PROPERTIES
                       FIXTURES_REQUIRED python_export
                       ENVIRONMENT "MVCNET_OPS_COMPOSITE=1;${MVCNET_PYTHON_TEST_ENV}")
endif()
