mvcnet_test_suite(mvcnet_live_tests mvcnet_live)
# The stop-on-signal test runs the tool itself.
target_compile_definitions(mvcnet_live_tests PRIVATE MVCNET_LIVE_TOOL="$<TARGET_FILE:mvcnet-live>")
add_dependencies(mvcnet_live_tests mvcnet-live)
