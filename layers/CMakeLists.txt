# flowclas_layers: Module, the flow layers, the flow, the Gaussian base, the heads, the model.
file(GLOB FLOWCLAS_LAYER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_layers SOURCES ${FLOWCLAS_LAYER_SOURCES} DEPS flowclas_graph)
# The public headers (include/flowclas/*.h, the only installed ones): the model uses their
# ScoreFormula, so every library above it, deploy/ and its installed consumers, sees them.
target_include_directories(flowclas_layers PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                  $<INSTALL_INTERFACE:include>)
