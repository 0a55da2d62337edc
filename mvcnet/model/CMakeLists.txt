# model: FuseNet, the MVCNet variants and their losses, checkpoints of the model,
# TorchScript export, inference. Depends on data (the multi-view batch) and the ops.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_model SHARED ${sources})
mvcnet_layer(mvcnet_model model)
mvcnet_torch_layer(mvcnet_model)
target_link_libraries(mvcnet_model PUBLIC mvcnet_data mvcnet_ops_registered)
