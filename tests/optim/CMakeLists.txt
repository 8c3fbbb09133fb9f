find_package(nlohmann_json REQUIRED)
add_project_test(adamw_test DEPS flowclas_optim nlohmann_json::nlohmann_json)
add_project_test(schedule_test DEPS flowclas_optim)
add_project_test(clip_test DEPS flowclas_optim)
