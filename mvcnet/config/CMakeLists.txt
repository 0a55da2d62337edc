# config: the strict YAML reader (base files, --set, provenance) and the YAML parser
# every reader uses (repeated keys refused). Depends on nothing.
add_library(mvcnet_config SHARED config.cpp yaml_file.cpp)
mvcnet_layer(mvcnet_config config)
target_link_libraries(mvcnet_config PUBLIC yaml-cpp)
