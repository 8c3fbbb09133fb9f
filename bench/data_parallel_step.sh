#!/usr/bin/env bash
# Data-parallel step time on this machine (docs/distributed.md): flowclas_train on one process with
# 2 compute threads against mpirun -np 2 with 1 thread each, at the default 16 MiB gradient buckets
# and at BUCKET_MIB (64 KiB: the synthetic model's 0.24 MiB of gradients in 4 buckets), all three
# alternating ROUNDS times so they see the same machine load. Per configuration: the median over
# rounds of the mean step time (steps 2.. of each run: step 0 carries Actnorm's init and the first
# encoder calls, step 1 is the first whose buckets can start during the backward), and for N = 2
# the means per step of the gradient reducer's log fields (train/gradient_reducer.h): the
# communication span (sync_comm_s: first bucket started to last sum done), the time waited for it
# after the backward (sync_wait_s), the share of the span hidden behind the backward
# (1 - wait / span), the buckets and how many started during the backward or were redone.
#
#   bash bench/data_parallel_step.sh            # ROUNDS=3 STEPS=12 BUILD=build BUCKET_MIB=0.0625
#
# ARGS defaults to the synthetic preset (8 blocks, 256 x 512 crops, batch 4, the built-in encoder).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3} STEPS=${STEPS:-12} BUILD=${BUILD:-build} BUCKET_MIB=${BUCKET_MIB:-0.0625}
ARGS=${ARGS:-"--preset=synthetic --loader_threads=1 --log_every=1000"}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for round in $(seq 1 "$ROUNDS"); do
  "$BUILD/apps/flowclas_train" $ARGS --steps="$STEPS" --threads=2 --run_dir="$OUT/n1_$round" \
    > /dev/null 2>&1
  mpirun --oversubscribe -np 2 "$BUILD/apps/flowclas_train" $ARGS --steps="$STEPS" --threads=1 \
    --run_dir="$OUT/n2_$round" > /dev/null 2>&1
  mpirun --oversubscribe -np 2 "$BUILD/apps/flowclas_train" $ARGS --steps="$STEPS" --threads=1 \
    --bucket_mib="$BUCKET_MIB" --run_dir="$OUT/n2b_$round" > /dev/null 2>&1
done
python3 - "$OUT" "$ROUNDS" "$BUCKET_MIB" <<'PY'
import json, statistics, sys
out, rounds, bucket_mib = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
def run(path):
    lines = [json.loads(l) for l in open(path + "/log.jsonl")]
    # it_per_s is cumulative since the first step: the time of steps 2.. from two of its values.
    t = lambda l: (l["step"] + 1) / l["it_per_s"]
    step = (t(lines[-1]) - t(lines[1])) / (len(lines) - 2)
    mean = lambda k: statistics.mean(l.get(k, 0) for l in lines[2:])
    return (step, mean("sync_comm_s"), mean("sync_wait_s"), mean("sync_s"), mean("sync_buckets"),
            mean("sync_early"), mean("sync_redone"))
print("| configuration | step time | comm span / step | waited after backward | hidden | reducer time | buckets (started in backward, redone) |")
print("|---|---:|---:|---:|---:|---:|---:|")
for name, label in (("n1", "N = 1, 2 threads"), ("n2", "N = 2, 1 thread each, 16 MiB buckets"),
                    ("n2b", "N = 2, 1 thread each, %g KiB buckets" % (bucket_mib * 1024))):
    r = [run("%s/%s_%d" % (out, name, i)) for i in range(1, rounds + 1)]
    med = lambda k: statistics.median(x[k] for x in r)
    if name == "n1":
        print("| %s | %.3f s | — | — | — | — | — |" % (label, med(0)))
        continue
    hidden = 1 - med(2) / med(1) if med(1) > 0 else 0
    print("| %s | %.3f s | %.1f ms | %.1f ms | %.0f %% | %.1f ms | %.1f (%.1f, %.1f) |" % (
        label, med(0), med(1) * 1e3, med(2) * 1e3, hidden * 100, med(3) * 1e3, med(4), med(5),
        med(6)))
PY
