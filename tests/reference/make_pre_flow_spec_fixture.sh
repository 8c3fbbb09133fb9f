#!/usr/bin/env bash
# The checkpoint of a run made before flows were data (commit c1288f7, the last without
# layers/flow_spec.h), and its log-likelihood map of one synthetic test frame, scored by that
# commit's flowclas_infer: tests/deploy/detector_test.cc loads it with today's code, which must
# read it as the official flow and score it as the old code did.
#
#   bash tests/reference/make_pre_flow_spec_fixture.sh BUILD_OF_C1288F7
#
# (BUILD_OF_C1288F7: a Release build folder of c1288f7 with its apps built.)
set -euo pipefail
build=$1
out=$(cd "$(dirname "$0")" && pwd)/fixtures/pre_flow_spec
tmp=$(mktemp -d)
"$build/apps/flowclas_train" --steps=2 --blocks=2 --mode=baseline --proj_dim=0 --run_dir="$tmp/run"
"$build/apps/flowclas_infer" --checkpoint="$tmp/run" --images=synthetic,size=1:test --out="$tmp/infer"
mkdir -p "$out"
cp "$tmp/run/checkpoint.bin" "$out/checkpoint.bin"
cp "$tmp/infer/synthetic_test_0_loglik.npy" "$out/synthetic_test_0_loglik.npy"
rm -rf "$tmp"
