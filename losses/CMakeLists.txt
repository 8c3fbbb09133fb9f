# flowclas_losses: the masked NLL, supervised InfoNCE with outlier sampling, cross-entropy,
# Lovasz-Softmax, and the hybrid objective (on tensors: no model runs here).
file(GLOB FLOWCLAS_LOSS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_losses SOURCES ${FLOWCLAS_LOSS_SOURCES}
                    DEPS flowclas_graph glog::glog)
