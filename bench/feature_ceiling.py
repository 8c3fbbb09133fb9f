#!/usr/bin/env python3
"""What an encoder's features allow on an anomaly test set, before any flow is trained.

Reads two files of bench/cell_features (the inlier training set and the anomaly test set) and
scores each test cell with
  - Gaussian mixtures (1 and 8 components, full covariance) fitted on the training set's
    non-void cells: a density baseline that never sees an outlier;
  - the same after a per-token LayerNorm across channels (the flow's official input norm);
  - a logistic regression fitted on the *test* anomalies themselves, 5-fold by frame: an upper
    bound, not a method.
Metrics are per pixel: each cell's score goes to its pixels, weighted by the cell's anomaly
fraction (nearest upsampling), void cells left out. Needs Debian's python3-sklearn.

  ./build/bench/cell_features --data=synthetic:train --out=/tmp/train.f32
  ./build/bench/cell_features --data=synthetic:test --out=/tmp/test.f32
  /usr/bin/python3 bench/feature_ceiling.py /tmp/train.f32 /tmp/test.f32 --channels 34 --cells 2048
"""
import argparse

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import average_precision_score, roc_curve
from sklearn.mixture import GaussianMixture
from sklearn.preprocessing import StandardScaler


def load(path, channels):
    a = np.fromfile(path, np.float32).reshape(-1, channels + 2)
    return a[:, 0].astype(int), a[:, 1], a[:, 2:]


def pixel_metrics(score, fraction):
    """AUPRC and FPR95 over pixels, a cell standing for its anomaly and inlier pixels."""
    s = np.concatenate([score, score])
    y = np.concatenate([np.ones_like(score), np.zeros_like(score)]).astype(bool)
    w = np.concatenate([fraction, 1 - fraction]) + 1e-12
    fpr, tpr, _ = roc_curve(y, s, sample_weight=w)
    return 100 * average_precision_score(y, s, sample_weight=w), 100 * fpr[np.searchsorted(tpr, 0.95)]


def layer_norm(x):
    return (x - x.mean(1, keepdims=True)) / np.sqrt(x.var(1, keepdims=True) + 1e-5)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("train")
    p.add_argument("test")
    p.add_argument("--channels", type=int, required=True, help="C of the features")
    p.add_argument("--cells", type=int, required=True, help="cells per frame (h x w)")
    p.add_argument("--fit_cells", type=int, default=100000, help="training cells the mixtures see")
    a = p.parse_args()
    train_label, _, train_x = load(a.train, a.channels)
    test_label, fraction, test_x = load(a.test, a.channels)
    keep = test_label != 255
    frame = np.arange(len(test_label)) // a.cells
    inliers = train_x[train_label != 255]
    inliers = inliers[:: max(1, len(inliers) // a.fit_cells)]

    rows = []
    for name, norm in (("", lambda x: x), ("LayerNorm, ", layer_norm)):
        scaler = StandardScaler().fit(norm(inliers))
        fit, test = scaler.transform(norm(inliers)), scaler.transform(norm(test_x))
        for k in (1, 8):
            gmm = GaussianMixture(k, covariance_type="full", random_state=0, max_iter=100).fit(fit)
            rows.append((f"{name}Gaussian mixture, {k} component(s), inlier cells",
                         pixel_metrics(-gmm.score_samples(test)[keep], fraction[keep])))
    test = StandardScaler().fit(inliers).transform(test_x)
    oracle = np.zeros(len(test))
    y = test_label == 1
    for fold in range(5):
        held = frame % 5 == fold
        fit = ~held & keep
        model = LogisticRegression(max_iter=1000).fit(test[fit], y[fit])
        oracle[held] = model.predict_proba(test[held])[:, 1]
    rows.append(("logistic regression on the test anomalies (oracle), 5-fold by frame",
                 pixel_metrics(oracle[keep], fraction[keep])))
    rows.append(("a perfect cell score (the cell's anomaly fraction)", pixel_metrics(fraction[keep], fraction[keep])))
    print("| scorer | AUPRC | FPR95 |\n|---|---:|---:|")
    for name, (auprc, fpr95) in rows:
        print(f"| {name} | {auprc:.1f} | {fpr95:.1f} |")


if __name__ == "__main__":
    main()
