cmake_minimum_required(VERSION 3.25)
project(mvcnet LANGUAGES C CXX)  # C: FindHDF5 probes its C library

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

option(MVCNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MVCNET_BUILD_BENCH "Build the benchmarks under tests/bench" ON)
# Checking builds (README "Reliability"; scripts/test.sh --sanitize, scripts/fuzz.sh):
# MVCNET_SANITIZE=address,undefined instruments everything built here; MVCNET_FUZZ adds
# libFuzzer coverage and the fuzz targets of tests/fuzz (clang only).
set(MVCNET_SANITIZE "" CACHE STRING "Sanitizers for -fsanitize= (empty: none)")
option(MVCNET_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(MVCNET_SANITIZE)
  # Errors stop the program (a finding is a failing test, not a line in a log).
  add_compile_options(-fsanitize=${MVCNET_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${MVCNET_SANITIZE})
endif()
if(MVCNET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MVCNET_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Any LibTorch >= 1.13 with a CMake package: Debian's libtorch-dev (found without help),
# the official LibTorch zip or a pip-installed torch (-DCMAKE_PREFIX_PATH=<its prefix>,
# e.g. python3 -c "import torch; print(torch.utils.cmake_prefix_path)"), CUDA or not.
find_package(Torch 1.13 REQUIRED)
# at::parallel_for is inline and only parallel in code compiled with OpenMP (the backend
# Debian's libtorch uses); without it our kernels would silently run on one thread.
find_package(OpenMP REQUIRED)

# Warnings for our code only; torch headers are system headers and stay quiet.
add_library(mvcnet_warnings INTERFACE)
# -Winvalid-pch: a precompiled header reused with other flags would silently be parsed again.
target_compile_options(mvcnet_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter -Winvalid-pch)

# Linking strictly: shared libraries refuse undefined symbols (a layer that uses one it
# does not link fails at build time), with the ELF linkers' flag; other platforms'
# linkers (Apple's ld refuses them by default) get nothing.
add_library(mvcnet_no_undefined INTERFACE)
if(CMAKE_SYSTEM_NAME MATCHES "Linux|BSD" AND NOT MVCNET_SANITIZE)
  target_link_options(mvcnet_no_undefined INTERFACE LINKER:--no-undefined)
endif()

add_subdirectory(ops)
add_subdirectory(mvcnet)
add_subdirectory(tools)

if(MVCNET_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MVCNET_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
