# One thin main() per job.
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog REQUIRED)

function(mvcnet_tool name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/main.cpp)
  target_link_libraries(${name} PRIVATE mvcnet CLI11::CLI11 spdlog::spdlog mvcnet_warnings)
endfunction()

mvcnet_tool(mvcnet-export)
mvcnet_tool(mvcnet-synth)
mvcnet_tool(mvcnet-prepare-nyu)
mvcnet_tool(mvcnet-track)
mvcnet_tool(mvcnet-eval)
mvcnet_tool(mvcnet-train)
mvcnet_tool(mvcnet-fuse)
