# libmvcnet: the library, one folder per concern (see README "Layout").
file(GLOB_RECURSE MVCNET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet SHARED ${MVCNET_SOURCES})
target_include_directories(mvcnet PUBLIC ${PROJECT_SOURCE_DIR})
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
target_link_libraries(mvcnet PUBLIC mvcnet_ops_registered ${TORCH_LIBRARIES} ${OpenCV_LIBS} Eigen3::Eigen
                      OpenMP::OpenMP_CXX PRIVATE yaml-cpp spdlog::spdlog mvcnet_warnings)
target_include_directories(mvcnet PUBLIC ${OpenCV_INCLUDE_DIRS})
target_precompile_headers(mvcnet PRIVATE <torch/torch.h>)
