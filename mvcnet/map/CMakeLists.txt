# map: the semantic 3D map (mvcnet-map's job): keyframes' class probabilities integrated
# into a TSDF with per-voxel class log-probabilities, meshes, pictures, scores. Depends on
# eval (scores) and config; Open3D (its scalable TSDF and marching cubes) only inside
# the volumes' .cpp files. Its code does not include LibTorch's headers, so it is compiled
# without their precompiled header (loading it costs about 20 s per file).
find_package(Open3D REQUIRED)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_map SHARED ${sources})
# The reference volume's helpers share names with the volume's: its own translation unit.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/reference_volume.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# The integration's inner loops (a fixed class count) are vectorised at -O3.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/semantic_volume.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON COMPILE_OPTIONS -O3)
mvcnet_layer(mvcnet_map map)
target_link_libraries(mvcnet_map PUBLIC mvcnet_eval mvcnet_config PRIVATE Open3D::Open3D
                      OpenMP::OpenMP_CXX)
