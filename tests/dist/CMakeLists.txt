# Tests of flowclas_dist in one process (the group of one every run without a launcher uses); the
# collectives across processes are tested through the binaries (tests/apps/distributed_test.cc).
add_project_test(process_group_test DEPS flowclas_dist)
