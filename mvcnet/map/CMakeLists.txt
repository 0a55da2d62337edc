# map: the semantic 3D map (mvcnet-map's job): keyframes' class probabilities integrated
# into a TSDF with per-voxel class log-probabilities, meshes, pictures, scores. Depends on
# eval (scores) and config; Open3D (its scalable TSDF and marching cubes) only inside
# semantic_volume.cpp.
find_package(Open3D REQUIRED)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_map SHARED ${sources})
mvcnet_layer(mvcnet_map map)
mvcnet_torch_layer(mvcnet_map)
target_link_libraries(mvcnet_map PUBLIC mvcnet_eval mvcnet_config PRIVATE Open3D::Open3D)
