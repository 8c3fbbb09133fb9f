# add_project_library(name SOURCES... DEPS...): one static library per top-level folder. The
# source-tree include directory is for the build only: installed consumers see include/flowclas/.
function(add_project_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
endfunction()

# add_project_test(name [DEPS...]): builds tests/<...>/<name>.cc into a GoogleTest binary and
# registers every TEST with ctest. The shared helpers (gradcheck) come with flowclas_testing.
function(add_project_test name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE flowclas_testing ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${name}."
                       PROPERTIES ENVIRONMENT "FLOWCLAS_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared")
endfunction()

# add_project_bench(name [DEPS...]): a Google Benchmark program from bench/<name>.cc.
function(add_project_bench name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
endfunction()
