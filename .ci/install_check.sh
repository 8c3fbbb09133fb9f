#!/usr/bin/env bash
# Install and deploy check (issue #16), called from .ci/run after `build/` is built:
#   1. cmake --install into a temporary prefix; configure and build examples/score_image against
#      it with find_package(FlowClas) alone, and run it on a synthetic scene;
#   2. flowclas_export a trained synthetic run to ONNX, validate it with the ONNX checker
#      (scripts/check_onnx.py, Debian's python3-onnx), and match its scores through OpenCV DNN
#      against the native scorer (bench/onnx_vs_native: also prints the times and the size).
# Uses RUN=<run folder> when given, else trains a short synthetic run itself.
set -euo pipefail
cd "$(dirname "$0")/.."

cmake --build build -j2 --target app_flowclas_train app_flowclas_infer app_flowclas_eval \
  app_flowclas_export app_flowclas_curves onnx_vs_native
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run=${RUN:-}
if [ -z "$run" ]; then
  run="$work/run"
  ./build/apps/flowclas_train --steps=10 --run_dir="$run" --log_every=10
fi

# 1. The installed package, used from outside the tree.
cmake --install build --prefix "$work/prefix"
# The one public header, and no private one.
test "$(cd "$work/prefix/include" && find . -type f)" = "./flowclas/detector.h"
# The encoder descriptions, for a program that runs without this source tree.
test -s "$work/prefix/share/flowclas/encoders/espnetv2_s2.0_cityscapes.json"
cmake -S examples/score_image -B "$work/example" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release
cmake --build "$work/example" -j2

# 2. The ONNX export of the run, at the synthetic scenes' 256 x 512; the bench also writes the
# scene the example scores.
./build/apps/flowclas_export --checkpoint="$run" --out="$work/model.onnx" --height=256 --width=512
/usr/bin/python3 scripts/check_onnx.py "$work/model.onnx"
./build/bench/onnx_vs_native --checkpoint="$run" --onnx="$work/model.onnx" \
  --scene_out="$work/scene.png"

"$work/example/score_image" "$run" "$work/scene.png"
test -s "$work/scene.png_mask.png"
"$work/prefix/bin/flowclas_infer" --help > /dev/null
echo "install check: installed package, example, ONNX export, checker and OpenCV DNN match OK"
