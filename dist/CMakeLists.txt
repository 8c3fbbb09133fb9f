# flowclas_dist: the processes of a data-parallel run (dist/process_group.h) on MPI when CMake
# finds it (Debian: libopenmpi-dev), else a single-process stand-in with the same interface.
# The project is C++ only: MPI's CXX component, without the deprecated C++ bindings (the C API).
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_project_library(flowclas_dist SOURCES process_group_common.cc process_group_mpi.cc
                      DEPS MPI::MPI_CXX)
  set(FLOWCLAS_WITH_MPI ON PARENT_SCOPE)  # the installed package config finds MPI too
else()
  message(STATUS "MPI not found: flowclas_* binaries run as a single process")
  add_project_library(flowclas_dist SOURCES process_group_common.cc process_group_single.cc)
  set(FLOWCLAS_WITH_MPI OFF PARENT_SCOPE)
endif()
