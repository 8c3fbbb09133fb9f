# flowclas_graph: tensors, the tape and every primitive op with its gradient.
file(GLOB FLOWCLAS_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cc)
add_project_library(flowclas_graph SOURCES ${FLOWCLAS_GRAPH_SOURCES}
                    DEPS Eigen3::Eigen Threads::Threads)
target_include_directories(flowclas_graph PUBLIC ${CERES_JET_INCLUDE_DIR})

# Float/double GEMM (graph/ops/gemm.cc) goes to OpenBLAS when Debian's libopenblas-dev is there: it
# picks AVX2/AVX-512 kernels at run time, which the portable Eigen build cannot. Eigen stays the
# reference path (and the only one for jets).
option(FLOWCLAS_USE_OPENBLAS "Back float/double GEMM with OpenBLAS when it is installed" ON)
if(FLOWCLAS_USE_OPENBLAS)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(OPENBLAS QUIET IMPORTED_TARGET openblas)
  endif()
  if(OPENBLAS_FOUND)
    target_link_libraries(flowclas_graph PRIVATE PkgConfig::OPENBLAS)
    set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/ops/gemm.cc APPEND PROPERTY COMPILE_DEFINITIONS
                 FLOWCLAS_HAVE_OPENBLAS)
    message(STATUS "flowclas_graph: GEMM backed by OpenBLAS ${OPENBLAS_VERSION}")
  else()
    message(STATUS "flowclas_graph: OpenBLAS not found, GEMM uses Eigen")
  endif()
endif()
