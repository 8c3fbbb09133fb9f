# flowclas_train: the training step (model on [mix; out] -> loss terms), the Table-5 mode table,
# the Trainer and its state, the run configuration, run folders and the training loop.
find_package(nlohmann_json REQUIRED)
file(GLOB FLOWCLAS_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_train SOURCES ${FLOWCLAS_TRAIN_SOURCES}
                    DEPS flowclas_model_io flowclas_layers flowclas_losses flowclas_optim flowclas_data flowclas_dist
                         nlohmann_json::nlohmann_json glog::glog)
