# The ONNX export, checked the way users run it: loaded by OpenCV DNN and matched with the C++
# scores on synthetic scenes (and on a real image with a real encoder when ../shared/data has one).
add_project_test(onnx_export_test DEPS flowclas_export flowclas_deploy flowclas_train)
# The test also runs scripts/check_onnx.py (the ONNX checker, Debian's python3-onnx) on an export.
target_compile_definitions(onnx_export_test PRIVATE FLOWCLAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# A flow layer without an ONNX mapping (the spline coupling) is refused by name.
add_project_test(spline_export_test DEPS flowclas_export flowclas_deploy flowclas_train)
