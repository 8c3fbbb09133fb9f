# flowclas_layers: Module, the flow layers, the flow, the Gaussian base, the heads, the model.
file(GLOB FLOWCLAS_LAYER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_layers SOURCES ${FLOWCLAS_LAYER_SOURCES} DEPS flowclas_graph)
