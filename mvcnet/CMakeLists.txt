# The library, one target per folder (README "Layout"). Each layer links only the
# layers below it, and sees only their headers: a layer's include root holds just its
# own folder (a link under build/layers/<folder>/mvcnet/), and a target reaches the
# roots of the layers it links. An include in the wrong direction is "No such file".
#
#   geometry   config       (io links config for its YAML parser, which refuses repeated
#      |       /  |         keys: every YAML and JSON file is read through it)
#      io ----+   |
#      |          |
#     data ------+------------+      dist (on io): fusion and train link it too
#    /    \                   |
#  model  eval               pose
#    |  \   |  \               |
# fusion train map             |
#    \_________\______________/
#                 live         (mvcnet-live: the three above on a stream)
#
# (ops and cpu_features, in ../ops, sit below model and pose.)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)

# The settings every layer target shares; `folder` is its folder under mvcnet/.
function(mvcnet_layer target folder)
  set(root ${PROJECT_BINARY_DIR}/layers/${folder})
  file(MAKE_DIRECTORY ${root}/mvcnet)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${root}/mvcnet/${folder} SYMBOLIC)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${root})
    return()
  endif()
  target_include_directories(${target} PUBLIC ${root})
  target_link_libraries(${target} PRIVATE mvcnet_warnings)
  # A call into a layer the target does not link fails here, not in a later program.
  target_link_libraries(${target} PRIVATE mvcnet_no_undefined)
  # One symbol for all (not CMake's <target>_EXPORTS): the reused precompiled header must
  # see the same macros in every layer.
  set_target_properties(${target} PROPERTIES DEFINE_SYMBOL MVCNET_BUILDING_LIBRARY)
endfunction()

# The torch headers dominate compile time: every layer that uses LibTorch reuses the one
# precompiled <torch/torch.h> of the lowest such layer (io), compiled with the same flags.
function(mvcnet_torch_layer target)
  target_link_libraries(${target} PUBLIC ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX)
  if(target STREQUAL "mvcnet_io")
    target_precompile_headers(${target} PRIVATE <torch/torch.h>)
  else()
    target_precompile_headers(${target} REUSE_FROM mvcnet_io)
  endif()
endfunction()

add_subdirectory(geometry)
add_subdirectory(config)
add_subdirectory(io)
add_subdirectory(dist)
add_subdirectory(data)
add_subdirectory(pose)
add_subdirectory(model)
add_subdirectory(eval)
add_subdirectory(train)
add_subdirectory(fusion)
add_subdirectory(map)
add_subdirectory(live)
