# Shared test helpers: the gradcheck (tests/gradcheck.h) and the ../shared/data locator.
add_library(flowclas_testing STATIC gradcheck.cc test_data.cc)
target_include_directories(flowclas_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(flowclas_testing PUBLIC flowclas_graph GTest::gtest)
target_compile_definitions(flowclas_testing PRIVATE FLOWCLAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One subfolder per library under test; each lists its tests with add_project_test().
foreach(dir ${FLOWCLAS_FOLDERS} project fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
