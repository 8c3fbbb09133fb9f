# Tests of the apps' support library (trainer, run folders) and, through the binaries, of the
# command-line behaviour.
add_project_test(trainer_test DEPS flowclas_app_support flowclas_eval)
