# flowclas_losses: the masked NLL, supervised InfoNCE with outlier sampling, cross-entropy,
# Lovasz-Softmax, and the hybrid objective with the paper's ablation modes.
file(GLOB FLOWCLAS_LOSS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_losses SOURCES ${FLOWCLAS_LOSS_SOURCES}
                    DEPS flowclas_layers flowclas_graph glog::glog)
