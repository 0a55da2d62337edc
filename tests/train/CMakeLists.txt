mvcnet_test_suite(mvcnet_train_tests mvcnet_train mvcnet_fusion mvcnet_cpu_features)
# The multi-process tests run the tools as child processes.
target_compile_definitions(mvcnet_train_tests PRIVATE
                           MVCNET_BIN_DIR="$<TARGET_FILE_DIR:mvcnet-train>")
add_dependencies(mvcnet_train_tests mvcnet-train mvcnet-fuse mvcnet-track mvcnet-export mvcnet-map
                 mvcnet-eval mvcnet-synth mvcnet-prepare-nyu)
