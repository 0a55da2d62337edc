# geometry: pinhole cameras and rigid transforms (Eigen; header-only). Depends on nothing.
add_library(mvcnet_geometry INTERFACE)
mvcnet_layer(mvcnet_geometry geometry)
target_link_libraries(mvcnet_geometry INTERFACE Eigen3::Eigen)
