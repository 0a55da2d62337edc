# config: the strict YAML reader (base files, --set, provenance). Depends on nothing.
add_library(mvcnet_config SHARED config.cpp)
mvcnet_layer(mvcnet_config config)
target_link_libraries(mvcnet_config PUBLIC yaml-cpp)
