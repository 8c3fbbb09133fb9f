#!/usr/bin/env bash
# FlowCLAS (full objective) and the ML-only baseline trained with the same CPU budget
# (`flowclas_train --preset=cpu`) on CamVid + the Cityscapes frames with COCO outliers and the
# frozen ESPNetv2-Cityscapes encoder, then both evaluated on Fishyscapes Static, SMIYC
# AnomalyTrack val and SMIYC ObstacleTrack val. Prints the Markdown table docs/results.md holds.
#
#   bash bench/real_data_run.sh [OUT_DIR]          # default OUT_DIR: runs/real_data
#
# Knobs (environment): SEED=0, STEPS (default: the preset's 200), FLAGS (more flowclas_train
# flags, e.g. FLAGS="--clip_norm=30"; the flags docs/results.md's runs changed), SHARED=../shared,
# BUILD=build, PARALLEL=1 (train both modes at once, one compute thread each — on 2 cores that
# finishes sooner than one after the other with 2 threads; 0: one after the other),
# MODES="full baseline" (which to train and evaluate), EVAL=1 (0: train only), EVAL_THREADS=0.
# Rerunning continues: a mode whose run folder holds a checkpoint resumes from it (an interrupted
# run, Ctrl-C, continues; a finished one is skipped, and so is an evaluation newer than its
# checkpoint); OUT_DIR/<mode>.train_seconds gets one line per training segment, and the table sums
# them.
# Needs the binaries (cmake --build build --target app_flowclas_train app_flowclas_eval) and
# python3 for the table. About 30 min of training and 15 min of evaluation on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${1:-runs/real_data}
STEPS=${STEPS:-200} SEED=${SEED:-0} FLAGS=${FLAGS:-} SHARED=${SHARED:-../shared} BUILD=${BUILD:-build}
PARALLEL=${PARALLEL:-1} MODES=${MODES:-full baseline} EVAL=${EVAL:-1}
EVAL_THREADS=${EVAL_THREADS:-0}
D=$SHARED/data
for need in camvid cityscapes coco_tiny encoders fishyscapes_static smiyc_ra21_val smiyc_ro21_val; do
  [[ -d $D/$need ]] || { echo "real_data_run: $D/$need is missing (see ../shared/data/README.md)" >&2; exit 1; }
done
mkdir -p "$OUT"

finished() {  # finished MODE: the run's log ends with the last step
  [[ -f $OUT/$1/log.jsonl ]] && tail -n 1 "$OUT/$1/log.jsonl" | grep -q "\"step\":$((STEPS - 1))[,}]"
}

train() {  # train MODE THREADS
  finished "$1" && return 0
  local start=$SECONDS resume=()
  [[ -f $OUT/$1/checkpoint.bin ]] && resume=(--resume="$OUT/$1")
  local given=()
  [[ ${#resume[@]} == 0 ]] && given=(--preset=cpu --mode="$1" \
    --data="camvid,map=cityscapes:$D/camvid+cityscapes:$D/cityscapes" \
    --outliers="coco:$D/coco_tiny" --seed="$SEED" $FLAGS)
  "$BUILD/apps/flowclas_train" "${resume[@]}" "${given[@]}" --steps="$STEPS" --threads="$2" \
    --log_every=25 --run_dir="$OUT/$1" >> "$OUT/$1.train.log" 2>&1
  echo $((SECONDS - start)) >> "$OUT/$1.train_seconds"
}

pids=()
for mode in $MODES; do
  if [[ $PARALLEL == 1 ]]; then train "$mode" 1 & pids+=($!); else train "$mode" 0; fi
done
for pid in "${pids[@]}"; do wait "$pid"; done
for mode in $MODES; do
  finished "$mode" || { echo "real_data_run: $mode stopped before step $STEPS (rerun to continue)" >&2; exit 1; }
done
[[ $EVAL == 1 ]] || exit 0

BENCHMARKS="fs_static=fishyscapes_static:$D/fishyscapes_static;smiyc_anomaly_val=smiyc_anomaly:$D/smiyc_ra21_val;smiyc_obstacle_val=smiyc_obstacle:$D/smiyc_ro21_val"
for mode in $MODES; do
  # Evaluated already, after the last checkpoint: keep it.
  [[ $OUT/$mode/eval/metrics.json -nt $OUT/$mode/checkpoint.bin && -f $OUT/$mode.eval_seconds ]] && continue
  start=$SECONDS
  "$BUILD/apps/flowclas_eval" --checkpoint="$OUT/$mode" --benchmarks="$BENCHMARKS" --threads="$EVAL_THREADS" \
    > "$OUT/$mode.eval.log" 2>&1
  echo $((SECONDS - start)) > "$OUT/$mode.eval_seconds"
done

python3 bench/results_table.py "$OUT" $MODES | tee "$OUT/results.md"
