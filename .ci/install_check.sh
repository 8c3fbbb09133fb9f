#!/usr/bin/env bash
# Install and deploy check, called from .ci/run after `build/` is built:
#   1. the installed package is the scoring library: cmake --install into a temporary prefix, which
#      must hold the public headers, the five scoring libraries and nothing of training; the
#      exported targets name no training library and no MPI; examples/score_image builds against
#      it with find_package(FlowClas) alone, links no MPI (ldd) and names neither MPI nor gflags
#      among its own NEEDED entries (readelf -d), and scores a synthetic scene;
#   2. the same with the shared libflowclas.so (a scoring-only tree built with FLOWCLAS_SHARED):
#      its dynamic symbols are the flowclas:: public API alone, the example links it, and a
#      program built with pkg-config alone (no CMake) scores the same scene and reads the version
#      header;
#   3. flowclas_export a trained synthetic run to ONNX, validate it with the ONNX checker
#      (scripts/check_onnx.py, Debian's python3-onnx), and match its scores through OpenCV DNN
#      against the native scorer (bench/onnx_vs_native: also prints the times and the size).
# Uses RUN=<run folder> when given, else trains a short synthetic run itself.
set -euo pipefail
cd "$(dirname "$0")/.."

cmake --build build -j2 --target app_flowclas_train app_flowclas_infer app_flowclas_eval \
  app_flowclas_export app_flowclas_curves onnx_vs_native
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "install check: $*" >&2; exit 1; }

run=${RUN:-}
if [ -z "$run" ]; then
  run="$work/run"
  ./build/apps/flowclas_train --steps=10 --run_dir="$run" --log_every=10
fi
# Runs of the new flows (--flow), which the installed Detector must load and score too; fastflow's
# graph goes through the same ONNX check (the spline's bin search has no OpenCV 4.6 mapping).
flow_runs="$work/flow_fastflow $work/flow_spline"
./build/apps/flowclas_train --steps=4 --flow="fastflow(steps=2)" --run_dir="$work/flow_fastflow" \
  --log_every=10
./build/apps/flowclas_train --steps=4 --flow="4x[actnorm, invconv, spline_coupling(bins=8, bound=3)]" \
  --run_dir="$work/flow_spline" --log_every=10
./build/apps/flowclas_export --checkpoint="$work/flow_fastflow" --out="$work/fastflow.onnx" \
  --height=256 --width=512
/usr/bin/python3 scripts/check_onnx.py "$work/fastflow.onnx"
./build/bench/onnx_vs_native --checkpoint="$work/flow_fastflow" --onnx="$work/fastflow.onnx"
# The ONNX export of the run, at the synthetic scenes' 256 x 512; the bench also writes the scene
# the examples score.
./build/apps/flowclas_export --checkpoint="$run" --out="$work/model.onnx" --height=256 --width=512
/usr/bin/python3 scripts/check_onnx.py "$work/model.onnx"
./build/bench/onnx_vs_native --checkpoint="$run" --onnx="$work/model.onnx" \
  --scene_out="$work/scene.png"

scoring_libs="libflowclas_deploy.a libflowclas_encoders.a libflowclas_graph.a
libflowclas_layers.a libflowclas_model_io.a"
version=$(sed -n 's/^project(flowclas_cpp VERSION \([0-9.]*\) .*/\1/p' CMakeLists.txt)

# check_package PREFIX: what an installed prefix holds and exports.
check_package() {
  local prefix=$1
  [ "$(cd "$prefix/include" && find . -type f | sort | paste -sd' ')" = \
    "./flowclas/detector.h ./flowclas/score_formula.h ./flowclas/version.h" ] || fail "$prefix/include: not the public headers alone"
  [ "$(cd "$prefix/lib" && ls ./*.a | xargs -n1 basename | sort | paste -sd' ')" = \
    "$(echo $scoring_libs | tr ' ' '\n' | sort | paste -sd' ')" ] || \
    fail "$prefix/lib: static libraries other than the scoring ones: $(ls "$prefix"/lib/*.a)"
  if cat "$prefix"/lib/cmake/FlowClas/*.cmake | grep -v '^ *#' | \
      grep -nE 'flowclas_(train|losses|optim|data|eval|dist|export)\b|MPI'; then
    fail "the exported targets name a training library or MPI"
  fi
  test -s "$prefix/share/flowclas/encoders/espnetv2_s2.0_cityscapes.json" || \
    fail "$prefix: no encoder descriptions"
  test -s "$prefix/lib/pkgconfig/flowclas.pc" || fail "$prefix: no pkg-config file"
}

# check_consumer BINARY: links no MPI and names neither MPI nor gflags itself; scores the scene
# with the run and with each flow run.
check_consumer() {
  local binary=$1
  if ldd "$binary" | grep -i mpi; then fail "$binary links MPI"; fi
  if readelf -d "$binary" | grep NEEDED | grep -iE 'mpi|gflags'; then
    fail "$binary names MPI or gflags among its NEEDED entries"
  fi
  for r in "$run" $flow_runs; do
    "$binary" "$r" "$work/scene.png"
    test -s "$work/scene.png_mask.png"
    rm "$work/scene.png_mask.png"
  done
}

# 1. The static package, used from outside the tree.
cmake --install build --prefix "$work/prefix"
check_package "$work/prefix"
cmake -S examples/score_image -B "$work/example" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release
cmake --build "$work/example" -j2
check_consumer "$work/example/score_image"
"$work/prefix/bin/flowclas_infer" --help > /dev/null

# 2. The shared library, from a tree of the scoring folders alone.
cmake -S . -B build-shared -DFLOWCLAS_SHARED=ON -DFLOWCLAS_BUILD_TESTS=OFF \
  -DFLOWCLAS_BUILD_BENCH=OFF -DFLOWCLAS_FOLDERS="graph;layers;model_io;encoders;deploy"
cmake --build build-shared -j2
cmake --install build-shared --prefix "$work/prefix-shared"
check_package "$work/prefix-shared"
so="$work/prefix-shared/lib/libflowclas.so"
test -L "$so" || fail "$so: not installed"
# The global dynamic symbols it defines (the thread-local slots of the tape stay in the table as
# local symbols, which nothing outside can bind to).
exported=$(nm -D --defined-only --extern-only "$so" | c++filt | cut -d' ' -f3-)
if echo "$exported" | grep -vE '^(flowclas::|typeinfo (name )?for flowclas::|vtable for flowclas::)' \
    | grep .; then
  fail "$so exports symbols outside the flowclas:: API"
fi
echo "$exported" | grep -q '^flowclas::Detector::Score' || fail "$so does not export the Detector"
echo "$exported" | grep -q '^flowclas::SetComputeThreads' || fail "$so does not export SetComputeThreads"
cmake -S examples/score_image -B "$work/example-shared" -DCMAKE_PREFIX_PATH="$work/prefix-shared" \
  -DCMAKE_BUILD_TYPE=Release -DFLOWCLAS_EXAMPLE_SHARED=ON
cmake --build "$work/example-shared" -j2
readelf -d "$work/example-shared/score_image" | grep NEEDED | grep -q 'libflowclas\.so' || \
  fail "the shared example does not link libflowclas.so"
check_consumer "$work/example-shared/score_image"
# pkg-config alone: the example, and the version header against CMakeLists.txt's version.
export PKG_CONFIG_PATH="$work/prefix-shared/lib/pkgconfig"
g++ -std=c++17 -O1 examples/score_image/score_image.cc -o "$work/score_image_pc" \
  $(pkg-config --cflags --libs flowclas) -lopencv_imgcodecs
LD_LIBRARY_PATH="$work/prefix-shared/lib" check_consumer "$work/score_image_pc"
printf '#include <flowclas/version.h>\n#include <cstdio>\nint main() { std::printf("%%d.%%d.%%d %%s", FLOWCLAS_VERSION_MAJOR, FLOWCLAS_VERSION_MINOR, FLOWCLAS_VERSION_PATCH, FLOWCLAS_VERSION_STRING); }\n' \
  > "$work/version.cc"
g++ -std=c++17 "$work/version.cc" -o "$work/version" $(pkg-config --cflags flowclas)
[ "$("$work/version")" = "$version $version" ] || fail "flowclas/version.h: $("$work/version"), CMakeLists.txt: $version"
echo "install check: static and shared packages (scoring only, no MPI or gflags), examples," \
  "pkg-config, version header, ONNX export, checker and OpenCV DNN match OK"
