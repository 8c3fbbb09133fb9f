# flowclas_eval: pixel-level anomaly metrics (exact and binned), mask-based score smoothing and its
# built-in segmenter, heatmaps, PR-curve and histogram figures, metrics reports, .npy / HDF5 output,
# and the benchmark run that scores a benchmark's frames (over ranks) into all of them.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ximgproc)
find_package(nlohmann_json REQUIRED)
# FindHDF5 probes its C wrapper compiler, so the C language must be on for that probe.
enable_language(C)
find_package(HDF5 REQUIRED COMPONENTS C)

file(GLOB FLOWCLAS_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_eval SOURCES ${FLOWCLAS_EVAL_SOURCES}
                    DEPS flowclas_graph flowclas_data ${OpenCV_LIBS} nlohmann_json::nlohmann_json
                         ${HDF5_C_LIBRARIES})
target_include_directories(flowclas_eval PUBLIC ${OpenCV_INCLUDE_DIRS})
# Public: tests read the written files back with the HDF5 C API.
target_include_directories(flowclas_eval PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(flowclas_eval PRIVATE ${HDF5_C_DEFINITIONS})

# Memory-scale check of the exact metrics (100 frames of 2048 x 1024); not part of the test suite.
if(FLOWCLAS_BUILD_BENCH)
  add_executable(eval_exact_metrics_bench bench/exact_metrics_bench.cc)
  target_link_libraries(eval_exact_metrics_bench PRIVATE flowclas_eval)
endif()
