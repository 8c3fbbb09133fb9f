# Tests of the apps' support library (trainer, run folders) and, through the binaries, of the
# command-line behaviour.
add_project_test(trainer_test DEPS flowclas_app_support flowclas_eval)

# The binaries themselves: bad input gives a one-line error and a non-zero exit; resume through
# the command line is bit-for-bit.
add_project_test(cli_test)
add_dependencies(cli_test app_flowclas_train app_flowclas_infer app_flowclas_eval)
target_compile_definitions(cli_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")
