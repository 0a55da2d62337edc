# data: datasets (synthetic world, TUM, NYU), sequence datasets, sampling, batches.
# Depends on io and geometry.
file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The NYU class tables (third_party/nyu) are compiled in: the tools need no data files.
foreach(table NYU894:nyu894_to_40_to_13.tsv NYU40:nyu40_to_13.tsv NYU_TRAIN:train_indices_1based.txt
        NYU_TEST:test_indices_1based.txt)
  string(REPLACE ":" ";" parts ${table})
  list(GET parts 0 var)
  list(GET parts 1 file)
  file(READ ${PROJECT_SOURCE_DIR}/third_party/nyu/${file} MVCNET_${var}_TSV)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/third_party/nyu/${file})
endforeach()
set(MVCNET_NYU_TRAIN ${MVCNET_NYU_TRAIN_TSV})
set(MVCNET_NYU_TEST ${MVCNET_NYU_TEST_TSV})
configure_file(nyu/class_tables.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/nyu_class_tables.cpp @ONLY)
add_library(mvcnet_data SHARED ${sources} ${CMAKE_CURRENT_BINARY_DIR}/nyu_class_tables.cpp)
mvcnet_layer(mvcnet_data data)
mvcnet_torch_layer(mvcnet_data)
target_link_libraries(mvcnet_data PUBLIC mvcnet_io PRIVATE ${HDF5_C_LIBRARIES})
target_include_directories(mvcnet_data PRIVATE ${HDF5_INCLUDE_DIRS})
