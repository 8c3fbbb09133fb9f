cmake_minimum_required(VERSION 3.16)
project(flowclas_cpp VERSION 0.1.0 LANGUAGES CXX)

# FlowCLAS in C++: a define-by-run graph (graph/), the flow and its heads (layers/), a trained
# model to and from files (model_io/), the frozen encoders (encoders/), the hybrid objective
# (losses/), AdamW (optim/), datasets and the training loader (data/), metrics and the benchmark
# run (eval/), the processes of a data-parallel run on MPI (dist/), the training loop, presets and
# run configuration (train/), scoring and the public Detector (deploy/), the ONNX exporter
# (export/), the gflags binaries (apps/), GoogleTest suites (tests/) and Google Benchmark programs
# (bench/).
# Every dependency comes from Debian 12 through find_package; nothing is downloaded.

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# On by default: the memory-bound kernels (element-wise ops, norms, the fused coupling update with
# Eigen's vectorised tanh/exp) then use the CPU's widest vectors (AVX-512 here) instead of SSE2,
# about 10 % of a training step (docs/performance.md). Turn it off for binaries that must run on
# other CPUs than the one that builds them.
option(FLOWCLAS_NATIVE "Compile for this machine's CPU (-march=native)" ON)
option(FLOWCLAS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FLOWCLAS_BUILD_BENCH "Build the Google Benchmark programs" ON)
# Precompiled Eigen, ceres/jet.h, gtest.h and the common standard headers (cmake/project_helpers.cmake):
# about a third less compile time. GCC only: clang refuses a header reused by targets whose
# definitions differ.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  option(FLOWCLAS_PCH "Precompile the third-party headers every file includes" ON)
  if(FLOWCLAS_PCH)
    add_compile_options(-Winvalid-pch)  # a header GCC cannot use is a warning, not a silent cost
  endif()
else()
  set(FLOWCLAS_PCH OFF)
endif()

# GNU gold links our binaries 3-4x faster than the default ld.bfd (0.43 s against 1.31 s for an
# ASan test binary here), and the suite is about 130 of them per tree. It comes with binutils.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  option(FLOWCLAS_GOLD "Link with GNU gold when the toolchain has it" ON)
  if(FLOWCLAS_GOLD)
    include(CheckCXXSourceCompiles)
    set(CMAKE_REQUIRED_LINK_OPTIONS -fuse-ld=gold)
    check_cxx_source_compiles("int main() { return 0; }" FLOWCLAS_HAVE_GOLD)
    unset(CMAKE_REQUIRED_LINK_OPTIONS)
    if(FLOWCLAS_HAVE_GOLD)
      add_link_options(-fuse-ld=gold)
    endif()
  endif()
endif()

# Designated initializers leave fields at their defaults on purpose: no missing-initializer noise.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
if(FLOWCLAS_NATIVE)
  add_compile_options(-march=native)
endif()
# GCC 12's -Wmaybe-uninitialized has false positives in its own headers that our flags reach: the
# AVX-512 intrinsics' _mm512_undefined_* values Eigen's packet math passes through (-march=native;
# GCC bug 105593, fixed in GCC 13), and std::regex's std::function members at the sanitizer trees'
# -O1 (tests/project/dependency_rule_test.cc).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13 AND
   (FLOWCLAS_NATIVE OR FLOWCLAS_SANITIZE))
  add_compile_options(-Wno-maybe-uninitialized)
endif()

# Sanitizers: FLOWCLAS_SANITIZE=address,undefined (or thread) instruments every target and stops
# at the first report (-fno-sanitize-recover). .ci/run builds such trees beside the normal one.
# FLOWCLAS_SANITIZE_SKIP leaves checks out (-fno-sanitize=...): .ci/run skips UBSan's pointer
# checks, which cost 2.6x in compile time (docs/robustness.md) and which ASan mostly covers.
set(FLOWCLAS_SANITIZE "" CACHE STRING "Comma-separated -fsanitize= list (address,undefined | thread)")
set(FLOWCLAS_SANITIZE_SKIP "" CACHE STRING "Comma-separated -fno-sanitize= list (e.g. vptr,alignment)")
if(FLOWCLAS_SANITIZE)
  add_compile_options(-fsanitize=${FLOWCLAS_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  if(FLOWCLAS_SANITIZE_SKIP)
    add_compile_options(-fno-sanitize=${FLOWCLAS_SANITIZE_SKIP})
  endif()
  add_link_options(-fsanitize=${FLOWCLAS_SANITIZE})
endif()
# libFuzzer targets (tests/fuzz/): needs clang; instruments everything for coverage. Configure a
# separate tree: CXX=clang++ cmake -B build-fuzz -DFLOWCLAS_FUZZ=ON -DFLOWCLAS_SANITIZE=address,undefined
option(FLOWCLAS_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
if(FLOWCLAS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FLOWCLAS_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# The scoring library as one shared libflowclas.so as well (cmake/install.cmake): every target is
# then built position-independent with hidden visibility, and the library exports only the public
# API of include/flowclas/ (FLOWCLAS_API). Off by default: the static libraries need neither.
option(FLOWCLAS_SHARED "Also build libflowclas.so, the scoring library as one shared library" OFF)
if(FLOWCLAS_SHARED)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  set(CMAKE_CXX_VISIBILITY_PRESET hidden)
  set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(gflags REQUIRED)
find_package(glog REQUIRED)
# Ceres is used header-only: ceres/jet.h gives the forward-mode dual numbers. No libceres link.
find_path(CERES_JET_INCLUDE_DIR ceres/jet.h PATHS /usr/include REQUIRED)

include(cmake/project_helpers.cmake)

# Libraries, in dependency order (each folder's CMakeLists.txt defines flowclas_<folder>). A tree
# may build a subset with its tests, e.g. the sanitizer trees of .ci/run: -DFLOWCLAS_FOLDERS="graph;data;eval"
# (a folder needs the ones it depends on; tests/fuzz comes with data, eval and graph).
set(FLOWCLAS_FOLDERS "graph;layers;model_io;encoders;losses;optim;data;eval;dist;train;deploy;export;apps"
    CACHE STRING
    "The library folders (and their tests) to build")
foreach(dir ${FLOWCLAS_FOLDERS})
  if(EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# cmake --install: the libraries behind FlowClas::flowclas, include/flowclas/, the binaries and the
# package config (cmake/install.cmake).
include(cmake/install.cmake)

if(FLOWCLAS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(FLOWCLAS_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
