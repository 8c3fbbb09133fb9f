#!/usr/bin/env bash
# Installs every Debian 12 package the project builds, tests and benchmarks with.
# Needs root (or sudo). Safe to run again.
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends \
  build-essential cmake pkg-config \
  libeigen3-dev libceres-dev libgflags-dev libgoogle-glog-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libopencv-dev libopencv-contrib-dev nlohmann-json3-dev libhdf5-dev libopenblas-dev libdnnl-dev \
  libonnx-dev libprotobuf-dev protobuf-compiler python3-onnx \
  libopenmpi-dev openmpi-bin
