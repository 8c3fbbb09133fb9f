# Layer tests: the flow contract over every flow layer, and each layer's own behaviour.
find_package(nlohmann_json REQUIRED)
file(GLOB FLOWCLAS_LAYER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(test_source ${FLOWCLAS_LAYER_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_project_test(${test_name} DEPS flowclas_layers nlohmann_json::nlohmann_json)
endforeach()
