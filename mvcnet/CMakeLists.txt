# libmvcnet: the library, one folder per concern (see README "Layout").
file(GLOB MVCNET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(mvcnet SHARED ${MVCNET_SOURCES})
target_include_directories(mvcnet PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mvcnet PUBLIC mvcnet_ops_registered ${TORCH_LIBRARIES} PRIVATE mvcnet_warnings)
target_precompile_headers(mvcnet PRIVATE <torch/torch.h>)
