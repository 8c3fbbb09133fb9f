#!/usr/bin/env python3
"""The Markdown table of docs/results.md from the run folders bench/real_data_run.sh wrote.

    python3 bench/results_table.py OUT_DIR MODE [MODE...]

Reads OUT_DIR/<mode>/eval/metrics.json, OUT_DIR/<mode>/config.json, OUT_DIR/<mode>.train_seconds
and OUT_DIR/<mode>.eval_seconds (train: one line per training segment, summed); prints one row per
(benchmark, mode).
"""
import json
import pathlib
import sys


def main():
    out = pathlib.Path(sys.argv[1])
    modes = sys.argv[2:]
    rows = {}
    for mode in modes:
        metrics = json.loads((out / mode / "eval" / "metrics.json").read_text())
        config = json.loads((out / mode / "config.json").read_text())
        train_s = sum(int(line) for line in (out / f"{mode}.train_seconds").read_text().split())
        eval_s = int((out / f"{mode}.eval_seconds").read_text())
        for d in metrics["datasets"]:
            rows.setdefault(d["dataset"], []).append((mode, d, config, train_s, eval_s))
    print("| benchmark | mode | AUPRC % | AP % | FPR95 % | AUROC % | steps | batch | "
          "train wall | eval wall |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, entries in rows.items():
        for mode, d, config, train_s, eval_s in entries:
            pct = lambda k: f"{100 * d[k]:.2f}" if d.get("defined", True) else "n/a"
            run = config["config"]  # config.json: the command's flags and the run's settings
            steps = run["optimisation"]["total_steps"]
            batch = run["data"]["loader"]["batch_size"]
            print(f"| {name} | {mode} | {pct('auprc')} | {pct('ap')} | {pct('fpr95')} | "
                  f"{pct('auroc')} | {steps} | {batch} | "
                  f"{train_s / 60:.0f} min | {eval_s / 60:.1f} min |")


if __name__ == "__main__":
    main()
