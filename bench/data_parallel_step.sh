#!/usr/bin/env bash
# Data-parallel step time on this machine (docs/distributed.md): flowclas_train on one process with
# 2 compute threads against mpirun -np 2 with 1 thread each, alternating ROUNDS times so both see
# the same machine load. Per configuration: the median over rounds of the mean step time (steps 2..
# of each run: step 0 carries Actnorm's init and the first encoder calls), and for N = 2 the mean
# time per step spent averaging gradients (sync_s) and of it waiting for sums (sync_wait_s).
#
#   bash bench/data_parallel_step.sh            # ROUNDS=3 STEPS=12 BUILD=build ARGS="..."
#
# ARGS defaults to the synthetic preset (8 blocks, 256 x 512 crops, batch 4, the built-in encoder).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3} STEPS=${STEPS:-12} BUILD=${BUILD:-build}
ARGS=${ARGS:-"--preset=synthetic --loader_threads=1 --log_every=1000"}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for round in $(seq 1 "$ROUNDS"); do
  "$BUILD/apps/flowclas_train" $ARGS --steps="$STEPS" --threads=2 --run_dir="$OUT/n1_$round" \
    > /dev/null 2>&1
  mpirun --oversubscribe -np 2 "$BUILD/apps/flowclas_train" $ARGS --steps="$STEPS" --threads=1 \
    --run_dir="$OUT/n2_$round" > /dev/null 2>&1
done
python3 - "$OUT" "$ROUNDS" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def run(path):
    lines = [json.loads(l) for l in open(path + "/log.jsonl")]
    # it_per_s is cumulative since the first step: the time of steps 2.. from two of its values.
    t = lambda l: (l["step"] + 1) / l["it_per_s"]
    step = (t(lines[-1]) - t(lines[1])) / (len(lines) - 2)
    sync = statistics.mean(l.get("sync_s", 0) for l in lines[2:])
    wait = statistics.mean(l.get("sync_wait_s", 0) for l in lines[2:])
    return step, sync, wait
print("| configuration | step time (median of %d) | gradient averaging / step | of it waiting |" % rounds)
print("|---|---:|---:|---:|")
for name, label in (("n1", "N = 1, 2 threads"), ("n2", "N = 2, 1 thread each")):
    r = [run("%s/%s_%d" % (out, name, i)) for i in range(1, rounds + 1)]
    med = lambda k: statistics.median(x[k] for x in r)
    print("| %s | %.3f s | %.1f ms | %.1f ms |" % (label, med(0), med(1) * 1e3, med(2) * 1e3))
PY
