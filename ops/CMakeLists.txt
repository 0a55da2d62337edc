# The CPU feature switch (AVX2 + FMA paths on or off): below the ops and the odometry,
# so both follow one switch without the odometry linking the ops. Shared, so the
# process has one switch however many libraries use it.
add_library(mvcnet_cpu_features SHARED cpu_features/cpu_features.cpp)
target_include_directories(mvcnet_cpu_features PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpu_features/include)
target_link_libraries(mvcnet_cpu_features PRIVATE mvcnet_warnings mvcnet_no_undefined)

# libmvcnet_ops: the custom ops. Depends on LibTorch only. A backend is a folder of
# kernels beside cpu/ and composite/ (src/backend.h, docs/design.md, "Ops").
file(GLOB MVCNET_OPS_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/cpu/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/composite/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/autograd/*.cpp)

add_library(mvcnet_ops SHARED ${MVCNET_OPS_SOURCES})
target_include_directories(mvcnet_ops PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mvcnet_ops PUBLIC ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX
                      PRIVATE mvcnet_cpu_features mvcnet_warnings mvcnet_no_undefined)
target_compile_options(mvcnet_ops PRIVATE -O3)
# The torch headers dominate compile time: parse them once per target.
target_precompile_headers(mvcnet_ops PRIVATE <ATen/ATen.h> <torch/library.h> <torch/autograd.h>)

# Consumers that use the ops only through the dispatcher (TorchScript, torch.ops) still
# need the library's static registrations: keep it linked even without a direct symbol
# (ELF linkers may drop it under --as-needed, Debian's default; others keep it).
add_library(mvcnet_ops_registered INTERFACE)
if(CMAKE_SYSTEM_NAME MATCHES "Linux|BSD")
  target_link_libraries(mvcnet_ops_registered INTERFACE -Wl,--no-as-needed mvcnet_ops
                        -Wl,--as-needed)
else()
  target_link_libraries(mvcnet_ops_registered INTERFACE mvcnet_ops)
endif()
