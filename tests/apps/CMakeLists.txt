# The binaries, through their command lines: bad input gives a one-line error and a non-zero
# exit; resume is bit-for-bit and takes the run's saved settings; --help opens with each binary's
# own flags; a released FlowCLAS checkpoint (the small fixture) scores benchmarks.
add_project_test(cli_test)
add_dependencies(cli_test app_flowclas_train app_flowclas_infer app_flowclas_eval app_flowclas_export)
target_compile_definitions(cli_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps"
                           FLOWCLAS_FIXTURE_DIR="${PROJECT_SOURCE_DIR}/tests/reference/fixtures")

# flowclas_train under SIGKILL at random moments (FLOWCLAS_CRASH_KILLS, 3 by default), a full disk
# and a read-only run folder.
find_package(nlohmann_json REQUIRED)
add_project_test(crash_safety_test DEPS nlohmann_json::nlohmann_json)
add_dependencies(crash_safety_test app_flowclas_train)
target_compile_definitions(crash_safety_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")

# flowclas_train and flowclas_eval under mpirun on localhost: N = 2 against N = 1, resume across
# N, ranks in sync, one rank's error ending all, evaluation split over the ranks, the log's batch
# and contrastive sizes against the loader's shards (skipped when the build has no MPI or mpirun is
# missing).
add_project_test(distributed_test DEPS flowclas_train nlohmann_json::nlohmann_json)
add_dependencies(distributed_test app_flowclas_train app_flowclas_eval)
target_compile_definitions(distributed_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")

# flowclas_train on real data (ONNX encoder, loader threads, a loaded machine) interrupted with
# SIGINT at random moments (FLOWCLAS_SOAK_INTERRUPTS, 3 by default) and resumed.
add_project_test(interrupt_soak_test DEPS nlohmann_json::nlohmann_json)
add_dependencies(interrupt_soak_test app_flowclas_train)
target_compile_definitions(interrupt_soak_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")

# flowclas_train --diagnose_every (logged on its steps, kept on resume, the same checkpoint) and
# flowclas_curves on the run's log: the PNG's size, a torn line named by file and line.
add_project_test(curves_test DEPS flowclas_eval)
add_dependencies(curves_test app_flowclas_train app_flowclas_curves)
target_compile_definitions(curves_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")

# Flows other than the official one (--flow) through every binary and the public Detector: every
# objective mode, resume after SIGKILL, eval, infer, export (or the layer it cannot map named).
add_project_test(flows_test DEPS flowclas_deploy flowclas_train nlohmann_json::nlohmann_json)
add_dependencies(flows_test app_flowclas_train app_flowclas_eval app_flowclas_infer
                 app_flowclas_export)
target_compile_definitions(flows_test PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")
