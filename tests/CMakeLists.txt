# The Python tests need an interpreter that imports torch: MVCNET_PYTHON if given, else
# the first of the interpreter CMake finds and the system's python3 that does (a
# pyenv or venv python3 first on PATH often has no torch). None: those tests are left out.
find_package(Python3 COMPONENTS Interpreter)
set(MVCNET_PYTHON "" CACHE FILEPATH "Python interpreter with torch for the Python tests")
if(NOT MVCNET_PYTHON)
  foreach(candidate ${Python3_EXECUTABLE} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "import torch" RESULT_VARIABLE no_torch
                    OUTPUT_QUIET ERROR_QUIET)
    if(no_torch EQUAL 0)
      set(MVCNET_PYTHON ${candidate} CACHE FILEPATH
          "Python interpreter with torch for the Python tests" FORCE)
      break()
    endif()
  endforeach()
endif()
if(MVCNET_PYTHON)
  message(STATUS "Python tests run with ${MVCNET_PYTHON}")
else()
  message(WARNING "No Python interpreter imports torch: the Python tests are left out "
                  "(set MVCNET_PYTHON to one that does)")
endif()
# Under sanitizers the op library needs the sanitizer runtime in the interpreter: the
# Python tests preload clang's shared ASan runtime (which carries UBSan's handlers too).
# Leaks are not checked there: CPython and torch keep their allocations until exit.
set(MVCNET_PYTHON_TEST_ENV "")
if(MVCNET_SANITIZE AND MVCNET_PYTHON)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-x86_64.so
                  OUTPUT_VARIABLE asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND EXISTS "${asan_runtime}")
    set(MVCNET_PYTHON_TEST_ENV LD_PRELOAD=${asan_runtime} ASAN_OPTIONS=detect_leaks=0)
  else()
    message(WARNING "Sanitized build without clang's shared ASan runtime: the Python tests "
                    "are left out (they need it preloaded)")
    set(MVCNET_PYTHON "")
  endif()
endif()
include(GoogleTest)

# A GoogleTest binary of every *_test.cpp in the calling folder, linked to the layers
# given after the name (it sees only their headers). All suites share one precompiled
# <torch/torch.h> + <gtest/gtest.h>, made by the first suite.
function(mvcnet_test_suite name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX
                        GTest::gtest_main mvcnet_warnings)
  target_compile_definitions(${name} PRIVATE MVCNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  get_property(pch_owner GLOBAL PROPERTY MVCNET_TEST_PCH)
  if(pch_owner)
    target_precompile_headers(${name} REUSE_FROM ${pch_owner})
  else()
    target_precompile_headers(${name} PRIVATE <torch/torch.h> <gtest/gtest.h>)
    set_property(GLOBAL PROPERTY MVCNET_TEST_PCH ${name})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

add_subdirectory(ops)
add_subdirectory(model)
add_subdirectory(data)
add_subdirectory(pose)
add_subdirectory(config)
add_subdirectory(eval)
add_subdirectory(train)
add_subdirectory(map)
add_subdirectory(live)
if(MVCNET_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The study's statistics (scripts/study_report.py): the standard library only, so any
# Python 3 runs it (the one CMake found, else the system's).
if(Python3_Interpreter_FOUND OR EXISTS /usr/bin/python3)
  if(Python3_Interpreter_FOUND)
    set(report_python ${Python3_EXECUTABLE})
  else()
    set(report_python /usr/bin/python3)
  endif()
  add_test(NAME study_report_py
           COMMAND ${report_python} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_study_report.py)
endif()
