# The public Detector: scores as flowclas_infer does, BGR and RGB, the mask at its threshold,
# errors as exceptions, and concurrent Score calls on one detector.
add_project_test(detector_test DEPS flowclas_deploy flowclas_train)  # train: the tiny run it scores
