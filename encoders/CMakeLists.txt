# flowclas_encoders: the frozen encoders f_phi behind one interface (encoders/encoder.h): OpenCV
# DNN models described by the committed JSON files (descriptions/), the built-in encoder, the
# DINOv2 ViT with Rein, and the factory that opens any of them from a spec.
find_package(OpenCV REQUIRED COMPONENTS core imgproc dnn)
find_package(nlohmann_json REQUIRED)

file(GLOB FLOWCLAS_ENCODER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_project_library(flowclas_encoders SOURCES ${FLOWCLAS_ENCODER_SOURCES}
                    DEPS flowclas_graph ${OpenCV_LIBS} nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(flowclas_encoders PUBLIC ${OpenCV_INCLUDE_DIRS})
# Where the committed encoder descriptions live (this source tree, then the installed copy of
# cmake/install.cmake), and the default place of the real model files (../shared/data/encoders
# beside the project); both can be overridden at run time.
include(GNUInstallDirs)
set(FLOWCLAS_ENCODER_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/flowclas/encoders CACHE INTERNAL "")
target_compile_definitions(flowclas_encoders PRIVATE
  FLOWCLAS_ENCODER_DESCRIPTION_DIR="${CMAKE_CURRENT_SOURCE_DIR}/descriptions"
  FLOWCLAS_INSTALLED_ENCODER_DIR="${CMAKE_INSTALL_PREFIX}/${FLOWCLAS_ENCODER_INSTALL_DIR}"
  FLOWCLAS_DEFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
