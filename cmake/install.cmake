# cmake --install: what a program outside this tree needs to use FlowCLAS.
#
#   <prefix>/include/flowclas/detector.h            the public API (pimpl: std + OpenCV core)
#   <prefix>/lib/libflowclas_*.a                    the static libraries behind it
#   <prefix>/lib/cmake/FlowClas/FlowClasConfig.cmake   find_package(FlowClas) -> FlowClas::flowclas
#   <prefix>/bin/flowclas_{train,infer,eval,export}
#   <prefix>/share/flowclas/encoders/*.json         the committed encoder descriptions
#
# Static libraries: nothing to ship or set up at run time beyond Debian's shared dependencies, and
# no -fPIC rebuild of the whole tree. Their link dependencies (OpenCV, glog, Eigen, nlohmann_json,
# Threads, dl for the dlopen()ed GEMM backends, MPI when built with it) are exported with the targets, and the config file
# finds them with find_dependency. Private headers (every folder of the tree) are not installed.
set(FLOWCLAS_INSTALLED_LIBRARIES flowclas_graph flowclas_layers flowclas_model_io flowclas_encoders
    flowclas_deploy)
foreach(lib ${FLOWCLAS_INSTALLED_LIBRARIES})
  if(NOT TARGET ${lib})
    return()  # a partial tree (FLOWCLAS_FOLDERS) installs nothing
  endif()
endforeach()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(FLOWCLAS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/FlowClas)

install(TARGETS ${FLOWCLAS_INSTALLED_LIBRARIES} EXPORT FlowClasTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/flowclas DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Found by encoders::EncoderDescriptionDir() at the configured prefix, or through
# $FLOWCLAS_ENCODER_DIR after an install to another one (cmake --install --prefix).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/encoders/descriptions/ DESTINATION ${FLOWCLAS_ENCODER_INSTALL_DIR}
        FILES_MATCHING PATTERN "*.json")
install(EXPORT FlowClasTargets NAMESPACE FlowClas:: DESTINATION ${FLOWCLAS_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/FlowClasConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/FlowClasConfig.cmake
                              INSTALL_DESTINATION ${FLOWCLAS_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/FlowClasConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/FlowClasConfig.cmake
              ${PROJECT_BINARY_DIR}/FlowClasConfigVersion.cmake
        DESTINATION ${FLOWCLAS_CMAKE_DIR})

foreach(app flowclas_train flowclas_infer flowclas_eval flowclas_export flowclas_curves)
  if(TARGET app_${app})
    install(TARGETS app_${app} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
