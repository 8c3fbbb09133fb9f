# flowclas_data: image decoding, dataset readers, the COCO outlier bank, the copy-paste mixer,
# synthetic road scenes, frozen encoders (OpenCV DNN and the built-in one), batching and prefetch.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(nlohmann_json REQUIRED)

file(GLOB FLOWCLAS_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_data SOURCES ${FLOWCLAS_DATA_SOURCES}
                    DEPS flowclas_graph ${OpenCV_LIBS} nlohmann_json::nlohmann_json glog::glog
                         Threads::Threads)
target_include_directories(flowclas_data PUBLIC ${OpenCV_INCLUDE_DIRS})
# Where the committed encoder descriptions live (this source tree, then the installed copy of
# cmake/install.cmake), and the default place of the real model files (../shared/data/encoders
# beside the project); both can be overridden at run time.
include(GNUInstallDirs)
set(FLOWCLAS_ENCODER_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/flowclas/encoders CACHE INTERNAL "")
target_compile_definitions(flowclas_data PRIVATE
  FLOWCLAS_ENCODER_DESCRIPTION_DIR="${CMAKE_CURRENT_SOURCE_DIR}/encoders"
  FLOWCLAS_INSTALLED_ENCODER_DIR="${CMAKE_INSTALL_PREFIX}/${FLOWCLAS_ENCODER_INSTALL_DIR}"
  FLOWCLAS_DEFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
