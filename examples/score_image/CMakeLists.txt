# A program outside the FlowCLAS tree that uses the installed package:
#   cmake -S examples/score_image -B build-example -DCMAKE_PREFIX_PATH=<prefix>
#   cmake --build build-example && ./build-example/score_image <run folder> <image> [threshold]
# -DFLOWCLAS_EXAMPLE_SHARED=ON links libflowclas.so (FlowClas::flowclas_shared, a package built
# with -DFLOWCLAS_SHARED=ON) instead of the static libraries (FlowClas::flowclas).
cmake_minimum_required(VERSION 3.16)
project(flowclas_score_image LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

option(FLOWCLAS_EXAMPLE_SHARED "Link the shared libflowclas.so" OFF)

find_package(FlowClas 0.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
add_executable(score_image score_image.cc)
if(FLOWCLAS_EXAMPLE_SHARED)
  target_link_libraries(score_image PRIVATE FlowClas::flowclas_shared opencv_imgcodecs)
else()
  target_link_libraries(score_image PRIVATE FlowClas::flowclas opencv_imgcodecs)
endif()
