# dist: several processes as one run, on c10d (PyTorch's distributed engine): the
# torchrun environment contract, the rendezvous store and process group, bucketed
# gradient all-reduce, replica checks and the local launcher (--nproc). Knows only
# LibTorch; train and fusion use it.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_dist SHARED ${sources})
mvcnet_layer(mvcnet_dist dist)
mvcnet_torch_layer(mvcnet_dist)
target_link_libraries(mvcnet_dist PUBLIC mvcnet_io)
