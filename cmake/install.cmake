# cmake --install: the scoring library, for programs outside this tree that load a trained run and
# score images. Nothing of training (losses, AdamW, the Trainer, datasets, MPI) is installed.
#
#   <prefix>/include/flowclas/{detector,score_formula,version}.h   the public API (std + OpenCV core)
#   <prefix>/lib/libflowclas_{graph,layers,model_io,encoders,deploy}.a
#                                                   the static scoring libraries
#   <prefix>/lib/libflowclas.so.<version>            the same as one shared library (FLOWCLAS_SHARED)
#   <prefix>/lib/cmake/FlowClas/FlowClasConfig.cmake   find_package(FlowClas) -> FlowClas::flowclas
#                                                   (static), FlowClas::flowclas_shared (shared)
#   <prefix>/lib/pkgconfig/flowclas.pc               pkg-config --cflags --libs flowclas
#   <prefix>/bin/flowclas_{train,infer,eval,export,curves}
#   <prefix>/share/flowclas/encoders/*.json         the committed encoder descriptions
#
# The static libraries' link dependencies (OpenCV core/imgproc/dnn, Eigen, nlohmann_json, Threads,
# dl for the dlopen()ed GEMM backends) are exported with the targets, and the config file finds
# them with find_dependency. Private headers (every folder of the tree) are not installed.
set(FLOWCLAS_SCORING_LIBRARIES flowclas_graph flowclas_layers flowclas_model_io flowclas_encoders
    flowclas_deploy)
foreach(lib ${FLOWCLAS_SCORING_LIBRARIES})
  if(NOT TARGET ${lib})
    return()  # a partial tree (FLOWCLAS_FOLDERS) without the scoring libraries installs nothing
  endif()
endforeach()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(FLOWCLAS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/FlowClas)
set(FLOWCLAS_INSTALLED_TARGETS ${FLOWCLAS_SCORING_LIBRARIES})

if(FLOWCLAS_SHARED)
  # One shared library from the static libraries' objects (built PIC with hidden visibility, see
  # CMakeLists.txt); cmake/libflowclas.map keeps its dynamic symbols to flowclas::'s public API.
  find_package(OpenCV REQUIRED COMPONENTS core imgproc dnn)
  add_library(flowclas_shared SHARED)
  foreach(lib ${FLOWCLAS_SCORING_LIBRARIES})
    target_sources(flowclas_shared PRIVATE $<TARGET_OBJECTS:${lib}>)
  endforeach()
  target_link_libraries(flowclas_shared PUBLIC opencv_core
                        PRIVATE opencv_imgproc opencv_dnn Threads::Threads ${CMAKE_DL_LIBS})
  target_include_directories(flowclas_shared
                             PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_options(flowclas_shared PRIVATE
                      -Wl,--version-script=${PROJECT_SOURCE_DIR}/cmake/libflowclas.map
                      -Wl,--no-undefined)
  set_target_properties(flowclas_shared PROPERTIES
                        OUTPUT_NAME flowclas VERSION ${PROJECT_VERSION}
                        SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
                        LINK_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/libflowclas.map)
  list(APPEND FLOWCLAS_INSTALLED_TARGETS flowclas_shared)
  set(FLOWCLAS_PC_LIBS "-lflowclas")
else()
  set(FLOWCLAS_PC_LIBS "-lflowclas_deploy -lflowclas_encoders -lflowclas_model_io")
  string(APPEND FLOWCLAS_PC_LIBS " -lflowclas_layers -lflowclas_graph -lpthread -ldl")
endif()

install(TARGETS ${FLOWCLAS_INSTALLED_TARGETS} EXPORT FlowClasTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/flowclas/detector.h
              ${PROJECT_SOURCE_DIR}/include/flowclas/score_formula.h
              ${PROJECT_BINARY_DIR}/include/flowclas/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flowclas)
# Found by encoders::EncoderDescriptionDir() at the configured prefix, or through
# $FLOWCLAS_ENCODER_DIR after an install to another one (cmake --install --prefix).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/encoders/descriptions/
        DESTINATION ${FLOWCLAS_ENCODER_INSTALL_DIR} FILES_MATCHING PATTERN "*.json")
install(EXPORT FlowClasTargets NAMESPACE FlowClas:: DESTINATION ${FLOWCLAS_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/FlowClasConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/FlowClasConfig.cmake
                              INSTALL_DESTINATION ${FLOWCLAS_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/FlowClasConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/FlowClasConfig.cmake
              ${PROJECT_BINARY_DIR}/FlowClasConfigVersion.cmake
        DESTINATION ${FLOWCLAS_CMAKE_DIR})
# The prefix relative to the .pc file itself (pkg-config's ${pcfiledir}), so that a package
# installed to another prefix (cmake --install --prefix) needs only PKG_CONFIG_PATH.
file(RELATIVE_PATH FLOWCLAS_PC_UP /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" FLOWCLAS_PC_UP "${FLOWCLAS_PC_UP}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/flowclas.pc.in ${PROJECT_BINARY_DIR}/flowclas.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/flowclas.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

foreach(app flowclas_train flowclas_infer flowclas_eval flowclas_export flowclas_curves)
  if(TARGET app_${app})
    install(TARGETS app_${app} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
