#!/usr/bin/env bash
# The test suite from where a user would run it, as that user (issue 28). The normal suite runs as
# root from CI's own clone; this one:
#   1. clones the tree into a 0700 folder owned by an unprivileged user (a fresh clone, since the
#      tests compile absolute paths in: a copy of the build would still run the original), with
#      ../shared beside it (copied: the user may not reach CI's own folder),
#   2. configures, builds and runs the Release suite there as that user, with the portable code
#      (-DFLOWCLAS_NATIVE=OFF: SSE2 for our own kernels, the libraries' run-time dispatch for
#      oneDNN's sgemm, which no other tree runs: the ASan tree is portable on OpenBLAS),
#   3. runs, as root, the tests of that tree that start a binary as another user (root in a 0700
#      folder it does not own: the binary is out of that user's reach).
# Runs as root (CI does); leaves nothing behind.
set -euo pipefail
cd "$(dirname "$0")/.."

user=flowclas-ci
id -u "$user" > /dev/null 2>&1 || useradd --create-home --shell /bin/bash "$user"
private=$(mktemp -d)  # mode 0700
trap 'rm -rf "$private"' EXIT
git clone -q --no-hardlinks "$PWD" "$private/flowclas-cpp"
cp -r ../shared "$private/shared"
chown -R "$user:" "$private"
chmod 0700 "$private"
echo "unprivileged suite: $(stat -c '%A %U' "$private") $private, as $user"

runuser -u "$user" -- bash -c "set -euo pipefail; cd '$private/flowclas-cpp'
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFLOWCLAS_NATIVE=OFF -DFLOWCLAS_BUILD_BENCH=OFF > /dev/null
  cmake --build build -j2 > build/build.log || { tail -50 build/build.log; exit 1; }
  cd build && ctest --output-on-failure -j2 --timeout 900"

(cd "$private/flowclas-cpp/build" && ctest --output-on-failure -R '^crash_safety_test\.')
echo "unprivileged suite: the portable build's tests pass as $user from a 0700 folder, and as root there"
