# io: atomic files, images, JSON, .npy, palettes, progress, plots, sequence files.
# Depends on geometry and config (its YAML parser).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mvcnet_io SHARED ${sources})
mvcnet_layer(mvcnet_io io)
mvcnet_torch_layer(mvcnet_io)
# Only npy.cpp uses LibTorch here (io's headers but npy.h include none of it): the other
# files skip the precompiled <torch/torch.h>, whose loading alone costs about 15 s a file.
# The header is still made here, for the layers above to reuse.
set(torch_free ${sources})
list(FILTER torch_free EXCLUDE REGEX "/npy\\.cpp$")
set_source_files_properties(${torch_free} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
# spdlog is public: its compile definitions must reach every layer that reuses the PCH.
target_link_libraries(mvcnet_io PUBLIC mvcnet_geometry mvcnet_config ${OpenCV_LIBS} yaml-cpp spdlog::spdlog)
find_package(ZLIB REQUIRED)  # CRC-32 of model archives (zip_integrity)
target_link_libraries(mvcnet_io PRIVATE ZLIB::ZLIB)
target_include_directories(mvcnet_io PUBLIC ${OpenCV_INCLUDE_DIRS})

# The version and commit every tool's --version and every output's provenance name:
# regenerated on each build (a new commit rewrites one small file; nothing else rebuilds).
set(version_info ${PROJECT_BINARY_DIR}/generated/version_info.cpp)
add_custom_target(mvcnet_version_info ALL
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${version_info}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/version_info.cmake
  BYPRODUCTS ${version_info}
  COMMENT "version and commit for --version and provenance"
  VERBATIM)
target_sources(mvcnet_io PRIVATE ${version_info})
# Outside the unity files: a new commit recompiles this one small file only.
set_source_files_properties(${version_info} PROPERTIES SKIP_PRECOMPILE_HEADERS ON
                            SKIP_UNITY_BUILD_INCLUSION ON)
add_dependencies(mvcnet_io mvcnet_version_info)
