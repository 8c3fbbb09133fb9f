# The public Detector: scores as flowclas_infer does for each formula, BGR and RGB, the mask at its
# threshold, errors naming what is at fault (and no flag), the compute pool's size, and concurrent
# Score calls on one detector.
add_project_test(detector_test DEPS flowclas_deploy flowclas_train flowclas_eval)  # train: the tiny run it scores
