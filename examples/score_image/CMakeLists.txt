# A program outside the FlowCLAS tree that uses the installed package:
#   cmake -S examples/score_image -B build-example -DCMAKE_PREFIX_PATH=<prefix>
#   cmake --build build-example && ./build-example/score_image <run folder> <image> [threshold]
cmake_minimum_required(VERSION 3.16)
project(flowclas_score_image LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(FlowClas REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
add_executable(score_image score_image.cc)
target_link_libraries(score_image PRIVATE FlowClas::flowclas opencv_imgcodecs)
