mvcnet_test_suite(mvcnet_data_tests mvcnet_model)
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(mvcnet_data_tests PRIVATE ${HDF5_C_LIBRARIES})
target_include_directories(mvcnet_data_tests PRIVATE ${HDF5_INCLUDE_DIRS})
