# flowclas_graph: tensors, the tape and every primitive op with its gradient.
file(GLOB FLOWCLAS_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/ops/*.cc)
add_project_library(flowclas_graph SOURCES ${FLOWCLAS_GRAPH_SOURCES}
                    DEPS Eigen3::Eigen Threads::Threads)
target_include_directories(flowclas_graph PUBLIC ${CERES_JET_INCLUDE_DIR})
