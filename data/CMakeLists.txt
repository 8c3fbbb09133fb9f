# flowclas_data: image decoding, dataset readers, the COCO outlier bank, the copy-paste mixer,
# synthetic road scenes, and the training loader (batching, encoding through encoders/, prefetch).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)

file(GLOB FLOWCLAS_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_data SOURCES ${FLOWCLAS_DATA_SOURCES}
                    DEPS flowclas_encoders flowclas_graph ${OpenCV_LIBS}
                         nlohmann_json::nlohmann_json glog::glog Threads::Threads)
target_include_directories(flowclas_data PUBLIC ${OpenCV_INCLUDE_DIRS})
