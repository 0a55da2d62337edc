# train: mvcnet-train's job (configs, the trainer, training checkpoints, validation).
# Depends on model, eval, config and dist.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_train SHARED ${sources})
mvcnet_layer(mvcnet_train train)
mvcnet_torch_layer(mvcnet_train)
target_link_libraries(mvcnet_train PUBLIC mvcnet_model mvcnet_eval mvcnet_config mvcnet_dist)
