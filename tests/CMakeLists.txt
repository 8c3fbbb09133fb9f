# Shared test helpers: the gradcheck (tests/gradcheck.h) and the ../shared/data locator.
add_library(flowclas_testing STATIC gradcheck.cc test_data.cc)
target_include_directories(flowclas_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flowclas_testing PUBLIC flowclas_graph GTest::gtest)
# On the one file that needs it, not the target: the target's definitions are part of the
# precompiled header every test reuses, and GCC refuses it in a file that lacks one of them.
set_source_files_properties(test_data.cc PROPERTIES
                            COMPILE_DEFINITIONS FLOWCLAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
use_precompiled_headers(flowclas_testing)

# One subfolder per library under test; each lists its tests with add_project_test().
foreach(dir ${FLOWCLAS_FOLDERS} project fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
