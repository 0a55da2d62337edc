# One thin main() per job, linked to the layer that does the job.
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog REQUIRED)

# What every tool shares (tools/common): --version, --threads, --no-progress, exit codes.
add_library(mvcnet_cli STATIC ${CMAKE_CURRENT_SOURCE_DIR}/common/tool_cli.cpp)
target_include_directories(mvcnet_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(mvcnet_cli PUBLIC CLI11::CLI11 mvcnet_io mvcnet_config PRIVATE mvcnet_warnings)

# A tool whose main() reaches all of <torch/torch.h> through its layer's headers (train,
# fuse, export) reuses the layers' precompiled header, and so is compiled with the
# layers' flags (-fPIC and their one export symbol); for the others it would cost more
# than it saves.
function(mvcnet_tool name layer)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/main.cpp)
  target_link_libraries(${name} PRIVATE ${layer} mvcnet_cli spdlog::spdlog mvcnet_warnings)
  if(name MATCHES "mvcnet-(train|fuse|export|live)")
    target_compile_options(${name} PRIVATE -fPIC)
    target_compile_definitions(${name} PRIVATE MVCNET_BUILDING_LIBRARY)
    target_precompile_headers(${name} REUSE_FROM mvcnet_io)
  endif()
endfunction()

mvcnet_tool(mvcnet-export mvcnet_model)
mvcnet_tool(mvcnet-synth mvcnet_data)
mvcnet_tool(mvcnet-prepare-nyu mvcnet_data)
mvcnet_tool(mvcnet-track mvcnet_pose)
mvcnet_tool(mvcnet-eval mvcnet_eval)
mvcnet_tool(mvcnet-train mvcnet_train)
mvcnet_tool(mvcnet-fuse mvcnet_fusion)
mvcnet_tool(mvcnet-map mvcnet_map)
mvcnet_tool(mvcnet-live mvcnet_live)
