#!/usr/bin/env bash
# Runs libFuzzer targets of a FLOWCLAS_FUZZ build for a while each, starting from the committed seed
# corpus (copied, so the committed one stays small), and keeps the logs and any crash inputs:
#   CXX=clang++ cmake -S . -B build-fuzz -DFLOWCLAS_FUZZ=ON -DFLOWCLAS_SANITIZE=address,undefined \
#       -DFLOWCLAS_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
#   cmake --build build-fuzz -j2 --target fuzz_npy ...
#   tests/fuzz/run_fuzzers.sh build-fuzz /tmp/fuzz-out 600 npy archive
# Every crash file found becomes a regression input under tests/fuzz/corpus/<target>/ (and a test).
set -euo pipefail
build=$1 out=$2 seconds=$3
shift 3
mkdir -p "$out"
for t in "$@"; do
  mkdir -p "$out/$t/corpus" "$out/$t/crashes"
  cp -n "$(dirname "$0")/corpus/$t"/* "$out/$t/corpus/" 2>/dev/null || true
  echo "== $t: ${seconds}s"
  "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=25 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$out/$t/crashes/" \
      "$out/$t/corpus" > "$out/$t/log.txt" 2>&1 || echo "   $t stopped with a finding: $out/$t/crashes"
  tail -n 12 "$out/$t/log.txt" | grep -E "stat::|Done|SUMMARY|ERROR" || true
done
