# fusion: mvcnet-fuse's job (views chosen, predicted, warped and summed into keyframes).
# Depends on model and dist.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_fusion SHARED ${sources})
mvcnet_layer(mvcnet_fusion fusion)
mvcnet_torch_layer(mvcnet_fusion)
target_link_libraries(mvcnet_fusion PUBLIC mvcnet_model mvcnet_dist)
