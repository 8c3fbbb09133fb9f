# The flowclas_* binaries and the support they share (start-up and help, progress, image inputs).
find_package(nlohmann_json REQUIRED)
if(NOT TARGET flowclas_deploy OR NOT TARGET flowclas_export)
  message(FATAL_ERROR "apps/ needs deploy/ and export/ in FLOWCLAS_FOLDERS (a tree configured "
                      "before they existed keeps the old list: reconfigure with -UFLOWCLAS_FOLDERS)")
endif()
add_project_library(flowclas_app_support
  SOURCES app_main.cc progress.cc image_inputs.cc
  DEPS flowclas_deploy flowclas_eval flowclas_dist gflags nlohmann_json::nlohmann_json)

# Targets are app_<name> (flowclas_eval is also the eval library's target); the binaries keep
# their names: build/apps/flowclas_train, ...
function(add_flowclas_app name source)
  add_executable(app_${name} ${source})
  set_target_properties(app_${name} PROPERTIES OUTPUT_NAME ${name})
  target_link_libraries(app_${name} PRIVATE flowclas_app_support gflags glog::glog)
  use_precompiled_headers(app_${name})
endfunction()

add_flowclas_app(flowclas_train train_main.cc)
add_flowclas_app(flowclas_infer infer_main.cc)
add_flowclas_app(flowclas_eval eval_main.cc)
add_flowclas_app(flowclas_export export_main.cc)
add_flowclas_app(flowclas_curves curves_main.cc)
target_link_libraries(app_flowclas_train PRIVATE flowclas_train)
target_link_libraries(app_flowclas_export PRIVATE flowclas_export)
