# eval: confusion matrices, the paper's scores, reports. Depends on data.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_eval SHARED ${sources})
mvcnet_layer(mvcnet_eval eval)
mvcnet_torch_layer(mvcnet_eval)
target_link_libraries(mvcnet_eval PUBLIC mvcnet_data)
