# One test binary per unit of graph/ (each gradchecks its ops and compares float with double).
add_project_test(tape_test DEPS flowclas_graph)
add_project_test(elementwise_test DEPS flowclas_graph)
add_project_test(pointwise_test DEPS flowclas_graph)
