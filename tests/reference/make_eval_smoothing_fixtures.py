#!/usr/bin/env python3
"""Golden fixture for eval/ mask-based score smoothing, computed as the official FlowCLAS code
does it (FlowCLAS.post_process_w_sam_masks): NumPy for the per-mask histogram and mean, PyTorch for
the in-place update of the float32 score map.

Writes tests/reference/fixtures/eval_smoothing.json. Run with Debian's python3-numpy/python3-torch:
    /usr/bin/python3 tests/reference/make_eval_smoothing_fixtures.py

Per case: a float32 score map (H x W), masks (row-major '0'/'1' strings) with predicted IoUs, and
the expected map after applying the masks in descending predicted-IoU order (stable: equal IoUs keep
their order), 20 bins. Cases cover overlapping masks (later masks see smoothed scores), an IoU tie,
a constant-score mask (the mode bin's half-open interval is empty: no change), an empty mask and
a mask whose mode bin is the last one.
"""
import json
import os

import numpy as np
import torch

RNG = np.random.default_rng(7)


def official_smoothing(scores, masks, ious, num_bins=20):
    anomaly_map = torch.from_numpy(scores.copy())
    order = sorted(range(len(masks)), key=lambda i: ious[i], reverse=True)
    for i in order:
        mask = torch.from_numpy(masks[i].astype(bool))
        values = anomaly_map[mask].numpy()
        if values.size == 0:
            continue  # the official code would fail on min() of an empty mask; SAM never emits one
        bins = np.linspace(values.min(), values.max(), num_bins + 1)
        hist, edges = np.histogram(values, bins=bins)
        k = np.argmax(hist)
        mode_min, mode_max = edges[k], edges[k + 1]
        mode_scores = values[(values >= mode_min) & (values < mode_max)]
        if len(mode_scores) > 0:
            anomaly_map[mask & ((anomaly_map < mode_min) | (anomaly_map > mode_max))] = \
                torch.tensor(mode_scores.mean())
    return anomaly_map.numpy()


def rect(h, w, y0, y1, x0, x1):
    m = np.zeros((h, w), np.uint8)
    m[y0:y1, x0:x1] = 1
    return m


def ellipse(h, w, cy, cx, ry, rx):
    yy, xx = np.mgrid[0:h, 0:w]
    return ((((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2) <= 1).astype(np.uint8)


def case(name, scores, masks, ious):
    expect = official_smoothing(scores, masks, ious)
    h, w = scores.shape
    return {
        "name": name, "height": h, "width": w,
        "scores": [float(v) for v in scores.ravel()],
        "masks": ["".join("1" if v else "0" for v in m.ravel()) for m in masks],
        "predicted_iou": [float(v) for v in ious],
        "expect": [float(v) for v in expect.ravel()],
        "changed": int(np.sum(expect != scores)),
    }


def main():
    h, w = 36, 48
    # Mixture: mostly low scores with speckle, a bright blob.
    base = (RNG.beta(2, 8, (h, w)) + 0.6 * ellipse(h, w, 20, 30, 6, 9) * RNG.random((h, w)))
    scores = base.astype(np.float32)
    masks = [rect(h, w, 0, 36, 0, 24), ellipse(h, w, 20, 30, 7, 10), rect(h, w, 10, 30, 15, 40),
             rect(h, w, 5, 9, 40, 46), np.zeros((h, w), np.uint8), rect(h, w, 25, 36, 0, 48)]
    ious = [0.91, 0.97, 0.91, 0.88, 0.99, 0.80]  # a tie at 0.91
    cases = [case("overlapping_masks", scores, masks, ious)]

    s2 = RNG.random((h, w)).astype(np.float32)
    s2[0:10, 0:10] = np.float32(0.375)  # constant region
    top = rect(h, w, 12, 24, 0, 48)
    s2[12:24, :] = np.where(RNG.random((12, w)) < 0.7, np.float32(0.9), 0.9 * s2[12:24, :])  # mode = max
    cases.append(case("constant_and_last_bin", s2, [rect(h, w, 0, 10, 0, 10), top], [0.9, 0.8]))

    s3 = (RNG.normal(0, 2, (h, w))).astype(np.float32)  # raw, unbounded scores
    m3 = [ellipse(h, w, 18, 24, 12, 20), rect(h, w, 0, 18, 0, 48), rect(h, w, 18, 36, 0, 48)]
    cases.append(case("unbounded_scores", s3, m3, [0.95, 0.93, 0.93]))

    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "fixtures", "eval_smoothing.json")
    with open(path, "w") as f:
        json.dump({"num_bins": 20, "cases": cases}, f)
    print("wrote", path, [(c["name"], c["changed"]) for c in cases])


if __name__ == "__main__":
    main()
