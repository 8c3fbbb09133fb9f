# flowclas_export: the scoring path after the encoder as an ONNX graph, written with Debian's
# protobuf and ONNX's own schema (libonnx-dev: onnx-ml.pb.h and the onnx_proto library).
# Debian's ONNX config names protobuf::libprotobuf without finding it.
find_package(Protobuf REQUIRED)
find_package(ONNX REQUIRED)
file(GLOB FLOWCLAS_EXPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_export SOURCES ${FLOWCLAS_EXPORT_SOURCES}
                    DEPS flowclas_layers onnx_proto)
