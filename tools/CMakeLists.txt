# One thin main() per job, linked to the layer that does the job.
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog REQUIRED)

function(mvcnet_tool name layer)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/main.cpp)
  target_link_libraries(${name} PRIVATE ${layer} CLI11::CLI11 spdlog::spdlog mvcnet_warnings)
endfunction()

mvcnet_tool(mvcnet-export mvcnet_model)
mvcnet_tool(mvcnet-synth mvcnet_data)
mvcnet_tool(mvcnet-prepare-nyu mvcnet_data)
mvcnet_tool(mvcnet-track mvcnet_pose)
mvcnet_tool(mvcnet-eval mvcnet_eval)
mvcnet_tool(mvcnet-train mvcnet_train)
mvcnet_tool(mvcnet-fuse mvcnet_fusion)
