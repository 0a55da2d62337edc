# The ops on their own: `cmake -S ops -B build-ops -DCMAKE_PREFIX_PATH=<LibTorch>` needs
# only a LibTorch (>= 1.13, CPU or CUDA) and a compiler; the Python package (ops/setup.py,
# `pip install --no-build-isolation ./ops`) builds this way against the installed torch.
# Inside the project (add_subdirectory from the top level) the project's settings apply.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.18)
  project(mvcnet_ops VERSION 0.9.0 LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  # The sources as a few unity files: each one pays for LibTorch's headers once.
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
  find_package(Torch 1.13 REQUIRED)
  find_package(OpenMP REQUIRED)
  add_library(mvcnet_warnings INTERFACE)
  target_compile_options(mvcnet_warnings INTERFACE
                         "$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra;-Wno-unused-parameter>")
  add_library(mvcnet_no_undefined INTERFACE)
  if(CMAKE_SYSTEM_NAME MATCHES "Linux|BSD")
    target_link_options(mvcnet_no_undefined INTERFACE LINKER:--no-undefined)
  endif()
  set(MVCNET_OPS_STANDALONE ON)
endif()

# CUDA kernels (src/cuda/, registered for the CUDA key): AUTO builds them when the
# LibTorch found has CUDA (its torch_cuda target; Debian's has none) and a CUDA compiler
# is there; ON insists; OFF leaves every GPU on the composite path.
set(MVCNET_OPS_CUDA AUTO CACHE STRING "Build the CUDA kernels: AUTO, ON or OFF")
set(mvcnet_ops_cuda OFF)
if(NOT MVCNET_OPS_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  check_language(CUDA)
  if(TARGET torch_cuda AND CMAKE_CUDA_COMPILER)
    set(mvcnet_ops_cuda ON)
  elseif(MVCNET_OPS_CUDA STREQUAL "ON")
    message(FATAL_ERROR "MVCNET_OPS_CUDA=ON needs a LibTorch with CUDA (torch_cuda) and nvcc")
  endif()
endif()
if(mvcnet_ops_cuda)
  enable_language(CUDA)
  message(STATUS "mvcnet_ops: CUDA kernels on (${CMAKE_CUDA_COMPILER})")
else()
  message(STATUS "mvcnet_ops: no CUDA kernels (GPUs run the composite path)")
endif()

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

if(mvcnet_ops_cuda)
  file(GLOB MVCNET_OPS_CUDA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cuda/*.cu)
  list(APPEND MVCNET_OPS_SOURCES ${MVCNET_OPS_CUDA_SOURCES})
  # The precompiled header is the C++ sources' (nvcc compiles its own headers).
  set_source_files_properties(${MVCNET_OPS_CUDA_SOURCES} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()

add_library(mvcnet_ops SHARED ${MVCNET_OPS_SOURCES})
target_include_directories(mvcnet_ops PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mvcnet_ops PUBLIC ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX
                      PRIVATE mvcnet_cpu_features mvcnet_warnings mvcnet_no_undefined)
target_compile_options(mvcnet_ops PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3>)
if(mvcnet_ops_cuda)
  # nvcc would contract a * b + c into FMAs the CPU kernels do not use (src/math/host_device.h).
  target_compile_options(mvcnet_ops PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false -O3>)
  # The GPU architectures are torch's (TORCH_CUDA_ARCH_LIST, or the GPU it detects); the
  # CUDA runtime is the shared one torch itself uses.
  set_target_properties(mvcnet_ops PROPERTIES CUDA_STANDARD 17 CUDA_RUNTIME_LIBRARY Shared)
endif()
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

# The standalone build installs the two libraries (the package's lib/) and the headers.
if(MVCNET_OPS_STANDALONE)
  # The ops find the CPU feature switch beside them wherever they are installed.
  set_target_properties(mvcnet_ops PROPERTIES INSTALL_RPATH "$ORIGIN")
  install(TARGETS mvcnet_ops mvcnet_cpu_features LIBRARY DESTINATION lib RUNTIME DESTINATION bin)
  install(DIRECTORY include/mvcnet_ops DESTINATION include)
  install(DIRECTORY cpu_features/include/mvcnet_cpu DESTINATION include)
endif()
