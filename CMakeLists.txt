cmake_minimum_required(VERSION 3.25)
project(mvcnet VERSION 0.9.0 LANGUAGES C CXX)  # C: FindHDF5 probes its C library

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

# Build time (docs/testing.md, "Build time"): every translation unit that sees LibTorch
# pays for loading its precompiled headers and instantiating its templates, so each
# target's sources are compiled as unity files of up to MVCNET_UNITY_BATCH sources
# (-DMVCNET_UNITY_BUILD=OFF for one file per unit, e.g. while editing one file). ccache is
# used when installed (never required), with the sloppiness precompiled headers need.
option(MVCNET_UNITY_BUILD "Compile each target's sources as a few unity files" ON)
set(MVCNET_UNITY_BATCH 8 CACHE STRING "Sources per unity file")
if(MVCNET_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${MVCNET_UNITY_BATCH})
endif()
find_program(MVCNET_CCACHE ccache)
if(MVCNET_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${MVCNET_CCACHE})
endif()

option(MVCNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MVCNET_BUILD_BENCH "Build the benchmarks under tests/bench" ON)
# Checking builds (docs/testing.md, "Sanitizers and fuzzing"; scripts/test.sh --sanitize, scripts/fuzz.sh):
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
# (C++ only: nvcc, compiling the ops' CUDA kernels where there are any, refuses them.)
target_compile_options(mvcnet_warnings INTERFACE
                       "$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra;-Wpedantic;-Wno-unused-parameter;-Winvalid-pch>")
# A unity file #includes the sources, so GCC takes a source's anonymous-namespace types as
# a header's and warns of their linkage (-Wsubobject-linkage): about the build, not the code.
if(MVCNET_UNITY_BUILD AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(mvcnet_warnings INTERFACE "$<$<COMPILE_LANGUAGE:CXX>:-Wno-subobject-linkage>")
endif()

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
