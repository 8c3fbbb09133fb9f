# Loss tests: golden values and gradients from PyTorch (tests/reference/fixtures/losses.json),
# gradchecks, and the objective's modes on a tiny model.
find_package(nlohmann_json REQUIRED)
file(GLOB FLOWCLAS_LOSS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(test_source ${FLOWCLAS_LOSS_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_project_test(${test_name} DEPS flowclas_losses nlohmann_json::nlohmann_json)
endforeach()
