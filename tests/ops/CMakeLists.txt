mvcnet_test_suite(mvcnet_ops_tests mvcnet_ops_registered mvcnet_cpu_features)

# The Debian interpreter is the one python3-torch is installed for.
add_test(NAME python_ops_roundtrip
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/../python/test_ops.py
                 $<TARGET_FILE:mvcnet_ops>)
