# One test binary per unit of graph/ (<unit>_test.cc); each gradchecks its ops and compares float
# with double.
file(GLOB FLOWCLAS_GRAPH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(test_source ${FLOWCLAS_GRAPH_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_project_test(${test_name} DEPS flowclas_graph)
endforeach()
