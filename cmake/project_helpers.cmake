# add_project_library(name SOURCES... DEPS...): one static library per top-level folder. The
# source-tree include directory is for the build only: installed consumers see include/flowclas/.
function(add_project_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  use_precompiled_headers(${name})
endfunction()

# Precompiled headers (FLOWCLAS_PCH, GCC): nearly every file includes Eigen/Core and ceres/jet.h
# through graph/tensor.h and graph/scalar.h, and every test gtest.h: parsing those costs about 2 s
# of the 3-10 s each file takes, so the build compiles them once per tree instead. Two headers:
# flowclas_graph's, which every other library, binary and benchmark reuses, and flowclas_testing's
# (the same plus gtest.h), which every test reuses. Only third-party and standard headers go in:
# one of ours would rebuild every file when it changes. They are included first into every file
# of the target, so a missing #include of one of them goes unnoticed in such a tree; the TSan tree
# of .ci/run and the installed-package check build without them and catch it.
set(FLOWCLAS_PCH_HEADERS <algorithm> <cmath> <cstdint> <functional> <memory> <stdexcept> <string>
    <utility> <vector> <Eigen/Core> <ceres/jet.h>)
function(use_precompiled_headers target)
  if(NOT FLOWCLAS_PCH)
    return()
  endif()
  if(target STREQUAL "flowclas_graph")
    target_precompile_headers(${target} PRIVATE ${FLOWCLAS_PCH_HEADERS})
  elseif(target STREQUAL "flowclas_testing")
    target_precompile_headers(${target} PRIVATE ${FLOWCLAS_PCH_HEADERS} <gtest/gtest.h>)
  else()
    get_target_property(libraries ${target} LINK_LIBRARIES)
    if("flowclas_testing" IN_LIST libraries)
      target_precompile_headers(${target} REUSE_FROM flowclas_testing)
    else()
      target_precompile_headers(${target} REUSE_FROM flowclas_graph)
    endif()
  endif()
endfunction()

# add_project_test(name [DEPS...]): builds tests/<...>/<name>.cc into a GoogleTest binary and
# registers every TEST with ctest. The shared helpers (gradcheck) come with flowclas_testing.
function(add_project_test name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE flowclas_testing ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  use_precompiled_headers(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${name}."
                       PROPERTIES ENVIRONMENT "FLOWCLAS_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared")
endfunction()

# add_project_bench(name [DEPS...]): a Google Benchmark program from bench/<name>.cc.
function(add_project_bench name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  use_precompiled_headers(${name})
endfunction()
