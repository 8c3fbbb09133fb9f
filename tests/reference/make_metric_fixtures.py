#!/usr/bin/env python3
"""Golden fixture for eval/ metrics: exact and binned pixel-level AUPRC, AP, AUROC, FPR95, F1.

Writes tests/reference/fixtures/eval_metrics.json. Run with Debian's python3-sklearn and
python3-torch:
    /usr/bin/python3 tests/reference/make_metric_fixtures.py

Exact cases (every distinct score a threshold) use scikit-learn:
  ap     average_precision_score                        (SMIYC / Fishyscapes AP)
  auprc  precision_recall_curve, then the trapezoid of torchmetrics `auc(recall, precision,
         reorder=True)`: a *stable* sort by recall, then np.trapz            (the paper's AUPRC)
  auroc  roc_curve(drop_intermediate=False) + auc
  fpr95  min FPR over the ROC points with TPR >= 0.95 (1.0 if none)
  f1     the official F1Threshold: 2PR / (P + R + 1e-10) on the PR curve, first argmax
Binned cases follow torchmetrics' binned curves: thresholds torch.linspace(0, 1, 5000) (float32),
`score >= t`, precision 0 where nothing is predicted, the (recall 0, precision 1) endpoint, no
(0, 0) ROC point; images whose valid scores leave [0, 1] are mapped with
(sigmoid(s) - sigmoid(0)) / (sigmoid(1) - sigmoid(0)).
Void (255) pixels are dropped before any of this. Scores are float32 (written as exact doubles).
Also written: numpy's float32 np.sum and mean of generated arrays of many lengths (the pairwise summation the score
smoothing reproduces) and the float32 threshold grid itself.
"""
import json
import os

import numpy as np
import torch
from sklearn.metrics import auc, average_precision_score, precision_recall_curve, roc_curve

RNG = np.random.default_rng(20240611)


def f32_list(a):
    return [float(x) for x in np.asarray(a, dtype=np.float32)]


def f1_best(precision, recall, thresholds):
    f1 = 2 * precision * recall / (precision + recall + 1e-10)
    k = int(np.argmax(f1))
    return float(f1[k]), float(thresholds[k])


def exact_expect(scores, labels):
    keep = labels != 255
    s = scores[keep].astype(np.float64)
    y = labels[keep].astype(np.int64)
    p, r, thr = precision_recall_curve(y, s)
    order = np.argsort(r, kind="stable")
    fpr, tpr, _ = roc_curve(y, s, drop_intermediate=False)
    ok = fpr[tpr >= 0.95]
    best, thr_best = f1_best(p, r, thr)
    return {
        "auprc": float(np.trapz(p[order], r[order])),
        "ap": float(average_precision_score(y, s)),
        "auroc": float(auc(fpr, tpr)),
        "fpr95": float(ok.min()) if ok.size else 1.0,
        "best_f1": best,
        "f1_threshold": thr_best,
        "num_points": int(np.unique(s).size),
    }


def torch_thresholds(n=5000):
    return torch.linspace(0, 1, n, dtype=torch.float32).numpy()


def shifted_sigmoid(s):
    sig = lambda x: 1.0 / (1.0 + np.exp(-x))
    return ((sig(s.astype(np.float64)) - 0.5) / (sig(1.0) - 0.5)).astype(np.float32)


def binned_expect(images):
    t = torch_thresholds()
    tps = np.zeros(t.size, np.int64)
    fps = np.zeros(t.size, np.int64)
    for scores, labels in images:
        keep = labels != 255
        s = scores[keep]
        y = labels[keep]
        if np.any((s < 0) | (s > 1)):
            s = shifted_sigmoid(s)
        ge = s[:, None] >= t[None, :]
        tps += ge[y == 1].sum(0)
        fps += ge[y == 0].sum(0)
    npos = sum(int(((l != 255) & (l == 1)).sum()) for _, l in images)
    nneg = sum(int(((l != 255) & (l == 0)).sum()) for _, l in images)
    pred = tps + fps
    precision = np.where(pred > 0, tps / np.maximum(pred, 1), 0.0)
    recall = tps / npos
    p_curve = np.concatenate([precision, [1.0]])
    r_curve = np.concatenate([recall, [0.0]])
    order = np.argsort(r_curve, kind="stable")
    auprc = float(np.trapz(p_curve[order], r_curve[order]))
    # AP over the points in decreasing threshold order.
    rd, pd = recall[::-1], precision[::-1]
    ap = float(np.sum(np.diff(np.concatenate([[0.0], rd])) * pd))
    fpr = (fps / nneg)[::-1]
    tpr = recall[::-1]
    ok = fpr[tpr >= 0.95]
    best, thr_best = f1_best(p_curve, r_curve, t)
    return {
        "auprc": auprc,
        "ap": ap,
        "auroc": float(np.trapz(tpr, fpr)),
        "fpr95": float(ok.min()) if ok.size else 1.0,
        "best_f1": best,
        "f1_threshold": thr_best,
        "num_points": int(t.size),
    }


def labels_with(n, p_anomaly, p_void):
    u = RNG.random(n)
    return np.where(u < p_anomaly, 1, np.where(u < p_anomaly + p_void, 255, 0)).astype(np.uint8)


def exact_cases():
    cases = []
    n = 1500
    y = labels_with(n, 0.2, 0.1)
    s = np.round(RNG.random(n) * 40 + (y == 1) * 12) / 50  # heavy ties
    cases.append(("random_ties_void", s.astype(np.float32), y))

    y = labels_with(1000, 0.3, 0.0)
    s = RNG.normal(0, 1, 1000) + 1.2 * (y == 1)
    cases.append(("continuous_logits", s.astype(np.float32), y))

    y = labels_with(400, 0.25, 0.05)
    s = np.where(y == 1, 0.6 + 0.4 * RNG.random(400), 0.5 * RNG.random(400))
    cases.append(("separable", s.astype(np.float32), y))

    y = labels_with(300, 0.3, 0.1)
    cases.append(("all_tied", np.full(300, 0.25, np.float32), y))

    y = labels_with(600, 0.3, 0.0)
    s = RNG.integers(-2, 3, 600).astype(np.float32) * 0.5
    s[s == 0] = np.where(RNG.random(int((s == 0).sum())) < 0.5, -0.0, 0.0)  # -0.0 ties +0.0
    cases.append(("signed_zeros", s, y))

    y = labels_with(500, 0.2, 0.0)
    s = RNG.random(500) - 0.5 * (y == 1)
    cases.append(("reversed", s.astype(np.float32), y))
    out = []
    for name, s, y in cases:
        out.append({"name": name, "mode": "exact", "images": [{"scores": f32_list(s),
                    "labels": [int(v) for v in y]}], "expect": exact_expect(s, y)})
    # Undefined cases: no anomaly, no inlier.
    y = np.where(RNG.random(50) < 0.2, 255, 0).astype(np.uint8)
    out.append({"name": "no_anomaly", "mode": "exact",
                "images": [{"scores": f32_list(RNG.random(50)), "labels": [int(v) for v in y]}],
                "problem": "no anomaly (label 1) pixel"})
    y = np.where(RNG.random(50) < 0.2, 255, 1).astype(np.uint8)
    out.append({"name": "no_inlier", "mode": "binned",
                "images": [{"scores": f32_list(RNG.random(50)), "labels": [int(v) for v in y]}],
                "problem": "no inlier (label 0) pixel"})
    return out


def binned_cases():
    t = torch_thresholds()
    out = []
    images = []
    for k in range(3):
        n = 700
        y = labels_with(n, 0.15, 0.1)
        s = np.clip(RNG.random(n) * 0.8 + 0.25 * (y == 1), 0, 1).astype(np.float32)
        on_grid = RNG.random(n) < 0.4  # scores exactly on thresholds: `>=` must count them
        s[on_grid] = t[RNG.integers(0, t.size, int(on_grid.sum()))]
        images.append((s, y))
    out.append({"name": "binned_unit_interval", "mode": "binned",
                "images": [{"scores": f32_list(s), "labels": [int(v) for v in y]} for s, y in images],
                "expect": binned_expect(images)})
    images = []
    y = labels_with(500, 0.2, 0.05)
    images.append(((RNG.random(500) * 0.7 + 0.3 * (y == 1)).astype(np.float32), y))
    y = labels_with(500, 0.2, 0.05)
    images.append(((RNG.normal(0, 2, 500) + 1.5 * (y == 1)).astype(np.float32), y))
    out.append({"name": "binned_mapped_logits", "mode": "binned",
                "images": [{"scores": f32_list(s), "labels": [int(v) for v in y]} for s, y in images],
                "expect": binned_expect(images), "images_mapped": 1})
    return out


def pairwise_values(n):
    """Exact float32 values from integer arithmetic, so the C++ test regenerates them:
    a_i = ((i * 2654435761 + n * 40503) mod 2^24) / 2^24."""
    i = np.arange(n, dtype=np.uint64)
    k = (i * np.uint64(2654435761) + np.uint64(n * 40503)) % np.uint64(1 << 24)
    return (k.astype(np.float64) / float(1 << 24)).astype(np.float32)


def pairwise_cases():
    out = []
    for n in list(range(1, 140, 3)) + [255, 256, 257, 1000, 8191, 8192, 8193, 16385, 30001]:
        a = pairwise_values(n)
        out.append({"n": n, "sum": float(np.sum(a)), "mean": float(a.mean())})
    return out


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    fixture = {
        "thresholds": f32_list(torch_thresholds()),
        "cases": exact_cases() + binned_cases(),
        "pairwise_sums": pairwise_cases(),
    }
    path = os.path.join(here, "fixtures", "eval_metrics.json")
    with open(path, "w") as f:
        json.dump(fixture, f)
    print("wrote", path)


if __name__ == "__main__":
    main()
