# flowclas_deploy: scoring an image at its native size (shared by the binaries) and the public
# Detector of include/flowclas/detector.h (include/ is a public include directory of
# flowclas_layers, whose model uses its ScoreFormula). Installed as FlowClas::flowclas
# (cmake/install.cmake).
add_project_library(flowclas_deploy SOURCES scoring.cc detector.cc
                    DEPS flowclas_model_io flowclas_encoders)
# flowclas/version.h is generated from the project's version (include/flowclas/version.h.in).
configure_file(${PROJECT_SOURCE_DIR}/include/flowclas/version.h.in
               ${PROJECT_BINARY_DIR}/include/flowclas/version.h @ONLY)
target_include_directories(flowclas_deploy PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
set_target_properties(flowclas_deploy PROPERTIES EXPORT_NAME flowclas)
