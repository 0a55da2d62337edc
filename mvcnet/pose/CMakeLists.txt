# pose: dense RGB-D odometry, keyframe tracking, the keyframe pose graph (Ceres),
# trajectory metrics, mvcnet-track's job. Depends on data, config and the CPU feature
# switch (not on the ops).
find_package(Ceres REQUIRED)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_pose SHARED ${sources})
mvcnet_layer(mvcnet_pose pose)
mvcnet_torch_layer(mvcnet_pose)
target_link_libraries(mvcnet_pose PUBLIC mvcnet_data mvcnet_config PRIVATE mvcnet_cpu_features Ceres::ceres)
