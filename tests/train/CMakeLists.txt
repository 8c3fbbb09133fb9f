# Tests of flowclas_train: the mode table, the training step on a tiny model, the Trainer (an
# end-to-end run on synthetic feature maps, bit-for-bit resume), the run configuration's strict
# JSON and its validation, the presets' and the flags' tables, the training loop in a run folder
# and the per-term gradient diagnostics.
foreach(t mode_spec_test training_step_test trainer_test run_config_test presets_test
          run_flags_test training_run_test diagnostics_test)
  add_project_test(${t} DEPS flowclas_train flowclas_eval)
endforeach()

# The gradient reducer and the ranks' consistency check on two ranks: each test runs itself again
# under mpirun -np 2 (tests/train/on_two_ranks.h; skipped without MPI or mpirun).
foreach(t gradient_reducer_test data_parallel_test)
  add_project_test(${t} DEPS flowclas_train)
  target_compile_definitions(${t} PRIVATE FLOWCLAS_APPS_DIR="${PROJECT_BINARY_DIR}/apps")
endforeach()
