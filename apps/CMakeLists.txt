# The flowclas_* binaries and the support they share (run folders, progress, the trainer).
find_package(nlohmann_json REQUIRED)
add_project_library(flowclas_app_support
  SOURCES run_folder.cc progress.cc trainer.cc
  DEPS flowclas_losses flowclas_optim flowclas_data nlohmann_json::nlohmann_json)

function(add_flowclas_app name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE flowclas_app_support gflags glog::glog)
endfunction()

add_flowclas_app(flowclas_train train_main.cc)
