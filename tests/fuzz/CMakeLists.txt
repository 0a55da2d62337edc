# libFuzzer targets (docs/testing.md, "Sanitizers and fuzzing"): one program per parser of outside input and
# one for the ops, each linked to the layer it reads with. Built only with MVCNET_FUZZ
# (clang: scripts/test.sh --sanitize, scripts/fuzz.sh). Each also runs as a test over
# its seed corpus (corpus/<name>/), so every finding kept there is replayed by the
# sanitized suite (its regression test in the ordinary suite is named in docs/reliability.md).
function(mvcnet_fuzz_target name)
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE ${ARGN} mvcnet_warnings)
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name}_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME fuzz_corpus.${name}
           COMMAND ${name}_fuzz -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_corpus.${name} PROPERTIES TIMEOUT 900)
endfunction()

mvcnet_fuzz_target(sequence mvcnet_io)
mvcnet_fuzz_target(config mvcnet_config)
mvcnet_fuzz_target(tum mvcnet_data)
mvcnet_fuzz_target(image mvcnet_io)
mvcnet_fuzz_target(nyu_raw mvcnet_data)
mvcnet_fuzz_target(checkpoint mvcnet_model)
mvcnet_fuzz_target(ops mvcnet_ops_registered)
mvcnet_fuzz_target(report mvcnet_eval)
mvcnet_fuzz_target(map_files mvcnet_io)
mvcnet_fuzz_target(volume_file mvcnet_map)
