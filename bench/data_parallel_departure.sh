#!/usr/bin/env bash
# How far a data-parallel run departs from one process on the same samples (docs/distributed.md):
# the default synthetic preset (global batch 4) for each seed of SEEDS and each step count of
# STEPS, once per configuration of CONFIGS, then flowclas_eval on the synthetic test set with the
# density score (README's numbers) and the official one. Per run: the loss terms and the
# contrastive N at step 0 and at the last step, the gradient norm at both, the mean step time, and
# the two scores' AUPRC / FPR95, as one Markdown table row.
#
#   bash bench/data_parallel_departure.sh        # SEEDS="0 1" STEPS="30 300" BUILD=build
#
# CONFIGS: "label:ranks:extra flags" entries separated by ';' (one process runs with 2 compute
# threads, each of N ranks with 1). The runs stay in OUT (default: a temporary folder, removed).
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=${SEEDS:-"0 1"} STEPS=${STEPS:-"30 300"} BUILD=${BUILD:-build}
CONFIGS=${CONFIGS:-"N = 1:1:;N = 2:2:"}
if [ -z "${OUT:-}" ]; then
  OUT=$(mktemp -d)
  trap 'rm -rf "$OUT"' EXIT
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
IFS=';' read -r -a configs <<< "$CONFIGS"
for seed in $SEEDS; do
  for steps in $STEPS; do
    for i in "${!configs[@]}"; do
      IFS=':' read -r label ranks extra <<< "${configs[$i]}"
      run="$OUT/s${seed}_n${steps}_c${i}"
      if [ "$ranks" = 1 ]; then
        launch=("$BUILD/apps/flowclas_train" --threads=2)
      else
        launch=(mpirun --oversubscribe -np "$ranks" "$BUILD/apps/flowclas_train" --threads=1)
      fi
      # shellcheck disable=SC2086
      "${launch[@]}" --seed="$seed" --steps="$steps" --log_every=1000 --run_dir="$run" $extra \
        > "$run.out" 2>&1
      "$BUILD/apps/flowclas_eval" --checkpoint="$run" --formula=density --examples=0 \
        --out="$run/eval_density" > /dev/null 2>&1
      "$BUILD/apps/flowclas_eval" --checkpoint="$run" --examples=0 --out="$run/eval_official" \
        > /dev/null 2>&1
      echo "$seed|$steps|$label|$run" >> "$OUT/runs.txt"
    done
  done
done
python3 - "$OUT/runs.txt" <<'PY'
import json, sys
def metrics(path):
    d = json.load(open(path + "/metrics.json"))["datasets"][0]
    return 100 * d["auprc"], 100 * d["fpr95"]
print("| seed | steps | run | step 0: ml / con / ce / lovasz / n | last: ml / con / ce / lovasz / n "
      "| grad norm 0 / last | s / step | AUPRC / FPR95 density | AUPRC / FPR95 official |")
print("|---:|---:|---|---|---|---|---:|---|---|")
for line in open(sys.argv[1]):
    seed, steps, label, run = line.rstrip("\n").split("|")
    log = [json.loads(l) for l in open(run + "/log.jsonl")]
    terms = lambda l: "%.4f / %.4f / %.4f / %.4f / %d" % (l["ml"], l["con"], l["ce"], l["lovasz"], l["n"])
    first, last = log[0], log[-1]
    print("| %s | %s | %s | %s | %s | %.3f / %.3f | %.2f | %.2f / %.2f | %.2f / %.2f |" % (
        seed, steps, label, terms(first), terms(last), first["grad_norm"], last["grad_norm"],
        1 / last["it_per_s"], *metrics(run + "/eval_density"), *metrics(run + "/eval_official")))
PY
