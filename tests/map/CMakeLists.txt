# Open3D: the tests read the written maps back with it, as a user's program would.
find_package(Open3D REQUIRED)
mvcnet_test_suite(mvcnet_map_tests mvcnet_map)
target_link_libraries(mvcnet_map_tests PRIVATE Open3D::Open3D)
