# flowclas_graph: tensors, the tape and every primitive op with its gradient.
file(GLOB FLOWCLAS_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cc)
# nlohmann_json (header-only) parses safetensors headers (graph/tensor_file.cc). Its header is on
# the default include path; linking the imported target would add -isystem /usr/include, which
# reorders the system directories and breaks <cmath>'s #include_next <math.h> in gemm.cc (whose
# own include directory is OpenBLAS's). So it is found, not linked.
find_package(nlohmann_json REQUIRED)
add_project_library(flowclas_graph SOURCES ${FLOWCLAS_GRAPH_SOURCES}
                    DEPS Eigen3::Eigen Threads::Threads)
# Build only: an installed consumer needs no ceres header, and an exported -isystem /usr/include
# would break <cmath>'s #include_next.
target_include_directories(flowclas_graph PUBLIC $<BUILD_INTERFACE:${CERES_JET_INCLUDE_DIR}>)

# Float/double GEMM (graph/ops/gemm.cc) goes to OpenBLAS when Debian's libopenblas-dev is there: it
# picks AVX2/AVX-512 kernels at run time, which the portable Eigen build cannot. Eigen stays the
# reference path (and the only one for jets). gemm.cc dlopen()s the library on first use, so that it
# can choose OpenBLAS's AVX-512 kernels on CPUs this OpenBLAS (0.3.21) does not recognise (Zen 4/5),
# which an environment variable read by OpenBLAS's load-time constructor decides.
option(FLOWCLAS_USE_OPENBLAS "Back float/double GEMM with OpenBLAS when it is installed" ON)
if(FLOWCLAS_USE_OPENBLAS)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(OPENBLAS QUIET openblas)
  endif()
  find_library(FLOWCLAS_OPENBLAS_LIBRARY NAMES openblas HINTS ${OPENBLAS_LIBRARY_DIRS})
  find_path(FLOWCLAS_CBLAS_INCLUDE_DIR cblas.h HINTS ${OPENBLAS_INCLUDE_DIRS})
  if(FLOWCLAS_OPENBLAS_LIBRARY AND FLOWCLAS_CBLAS_INCLUDE_DIR)
    # The real file behind the libopenblas.so symlink (e.g. libopenblas.so.0), for dlopen().
    get_filename_component(openblas_file ${FLOWCLAS_OPENBLAS_LIBRARY} REALPATH)
    set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/ops/gemm.cc APPEND PROPERTY COMPILE_DEFINITIONS
                 FLOWCLAS_OPENBLAS_PATH="${openblas_file}")
    set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/ops/gemm.cc APPEND PROPERTY INCLUDE_DIRECTORIES
                 ${FLOWCLAS_CBLAS_INCLUDE_DIR})
    target_link_libraries(flowclas_graph PRIVATE ${CMAKE_DL_LIBS})
    message(STATUS "flowclas_graph: GEMM backed by OpenBLAS (${openblas_file})")
  else()
    message(STATUS "flowclas_graph: OpenBLAS not found, GEMM uses Eigen")
  endif()
endif()

# Float GEMM prefers oneDNN's sgemm (Debian's libdnnl-dev; the library PyTorch's CPU kernels use
# here): its JIT picks AVX-512 code on any CPU that has it, without OpenBLAS's CPU table, and it ran
# 1.2-1.5x faster than OpenBLAS's Haswell kernels on the conv shapes (bench/conv2d_bench.cc,
# docs/performance.md). Also dlopen()ed; $FLOWCLAS_SGEMM=openblas picks OpenBLAS instead. Float
# convolutions with k > 1 use its convolution primitives (Winograd for 3x3 where the CPU has it:
# graph/ops/conv2d_onednn.h).
option(FLOWCLAS_USE_ONEDNN "Back float GEMM and convolutions with oneDNN when it is installed" ON)
if(FLOWCLAS_USE_ONEDNN)
  find_library(FLOWCLAS_DNNL_LIBRARY NAMES dnnl)
  find_path(FLOWCLAS_DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.h)
  if(FLOWCLAS_DNNL_LIBRARY AND FLOWCLAS_DNNL_INCLUDE_DIR)
    get_filename_component(dnnl_file ${FLOWCLAS_DNNL_LIBRARY} REALPATH)
    # The library's users (graph/ops/onednn.h): the GEMM and the convolution primitives.
    set(dnnl_users ${CMAKE_CURRENT_SOURCE_DIR}/ops/gemm.cc ${CMAKE_CURRENT_SOURCE_DIR}/ops/onednn.cc
                   ${CMAKE_CURRENT_SOURCE_DIR}/ops/conv2d_onednn.cc)
    set_property(SOURCE ${dnnl_users} APPEND PROPERTY COMPILE_DEFINITIONS
                 FLOWCLAS_DNNL_PATH="${dnnl_file}")
    set_property(SOURCE ${dnnl_users} APPEND PROPERTY INCLUDE_DIRECTORIES
                 ${FLOWCLAS_DNNL_INCLUDE_DIR})
    target_link_libraries(flowclas_graph PRIVATE ${CMAKE_DL_LIBS})
    message(STATUS "flowclas_graph: float GEMM backed by oneDNN (${dnnl_file})")
  endif()
endif()
