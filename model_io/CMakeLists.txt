# flowclas_model_io: a trained model to and from files, apart from training: our checkpoints'
# model and architecture, the released FlowCLAS Lightning checkpoints, the run folder's layout, and
# the strict JSON field lists the run configuration also uses.
find_package(nlohmann_json REQUIRED)
file(GLOB FLOWCLAS_MODEL_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_model_io SOURCES ${FLOWCLAS_MODEL_IO_SOURCES}
                    DEPS flowclas_layers nlohmann_json::nlohmann_json)
