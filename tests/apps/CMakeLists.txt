# The binaries, through their command lines: bad input gives a one-line error and a non-zero
# exit; resume is bit-for-bit and takes the run's saved settings; --help opens with each binary's
# own flags.
add_project_test(cli_test)
add_dependencies(cli_test app_flowclas_train app_flowclas_infer app_flowclas_eval)
target_compile_definitions(cli_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")
