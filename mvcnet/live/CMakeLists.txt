# live: online semantic mapping from a stream (mvcnet-live's job): tracking, segmentation,
# keyframe fusion and the map as pipeline stages on their own threads. The top layer:
# links pose (odometry), fusion (the predictor and the fusion rule) and map (the volume).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_live SHARED ${sources})
mvcnet_layer(mvcnet_live live)
mvcnet_torch_layer(mvcnet_live)
target_link_libraries(mvcnet_live PUBLIC mvcnet_fusion mvcnet_map mvcnet_pose mvcnet_model
                      mvcnet_data mvcnet_io)
