#!/usr/bin/env python3
"""Golden fixture for graph/ops/resize: torch.nn.functional.interpolate forward and backward.

Writes tests/reference/fixtures/resize.txt. Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_resize_fixtures.py
The format is plain text so the C++ test needs no JSON reader: one array per line,
    <key> <count> <value_1> ... <value_count>
with keys
    input                          a fixed 1 x 2 x 3 x 5 input (float64)
    g_<H>x<W>                      a fixed cotangent of shape 1 x 2 x H x W (cosines, 4 decimals)
    <mode>_<H>x<W>_y               interpolate(input, size=(H, W), mode=<mode>) (align_corners=False)
    <mode>_<H>x<W>_gx              d <g_HxW, y> / d input (torch autograd)
    idx_<mode>_<in>_<out>          the source index of each output along one axis of size in
    labels, labels_<mode>_4x5      a 9 x 11 uint8 label map and its nearest downsampling
for mode in bilinear, nearest, nearest-exact. Everything runs in float64 (the index tables in
torch's own float arithmetic, which is what the C++ side must reproduce).
"""
import math
import os

import torch
import torch.nn.functional as F

SIZES = [(7, 8), (2, 3), (5, 2), (3, 5), (6, 10), (1, 1), (24, 40)]
# Axis sizes of the FlowCLAS pipeline (ViT-14 grids of 518 x 1036 and 540 x 960 crops, the 8x
# score upsampling) besides the exhaustive small table.
REAL_AXES = [(518, 37), (1036, 74), (1024, 73), (512, 36), (37, 518), (74, 1036), (32, 256),
             (64, 512), (540, 38), (960, 68), (1080, 77), (1001, 37), (100, 33)]


def interp(x, size, mode):
    if mode == "bilinear":
        return F.interpolate(x, size=size, mode=mode, align_corners=False)
    return F.interpolate(x, size=size, mode=mode)


def line(key, values):
    text = [str(int(v)) if float(v).is_integer() else repr(float(v)) for v in values]
    return key + " " + str(len(text)) + " " + " ".join(text)


def main():
    lines = []
    n = 2 * 3 * 5
    x0 = torch.tensor([math.sin(0.7 * i + 0.3) * (1 + 0.1 * i) for i in range(n)],
                      dtype=torch.float64).reshape(1, 2, 3, 5)
    lines.append(line("input", x0.flatten().tolist()))
    for (h, w) in SIZES:
        g = torch.tensor([round(math.cos(0.37 * j + 0.1), 4) for j in range(2 * h * w)],
                         dtype=torch.float64).reshape(1, 2, h, w)
        lines.append(line("g_%dx%d" % (h, w), g.flatten().tolist()))
        # The 8x upsampling (the score path) is checked for bilinear only, to keep the file small.
        for mode in ("bilinear",) if (h, w) == (24, 40) else ("bilinear", "nearest", "nearest-exact"):
            x = x0.clone().requires_grad_(True)
            y = interp(x, (h, w), mode)
            (y * g).sum().backward()
            key = "%s_%dx%d" % (mode, h, w)
            lines.append(line(key + "_y", y.detach().flatten().tolist()))
            lines.append(line(key + "_gx", x.grad.flatten().tolist()))
    axes = [(i, o) for i in range(1, 25) for o in range(1, 25)] + REAL_AXES
    for mode in ("nearest", "nearest-exact"):
        for (i, o) in axes:
            src = torch.arange(i, dtype=torch.float64).reshape(1, 1, 1, i)
            idx = interp(src, (1, o), mode).flatten().tolist()
            lines.append(line("idx_%s_%d_%d" % (mode, i, o), idx))
    classes = list(range(19)) + [254, 255]
    labels = torch.tensor([classes[(7 * k + k // 11) % len(classes)] for k in range(9 * 11)],
                          dtype=torch.uint8).reshape(1, 1, 9, 11)
    lines.append(line("labels", labels.flatten().tolist()))
    for mode in ("nearest", "nearest-exact"):
        lines.append(line("labels_%s_4x5" % mode, interp(labels, (4, 5), mode).flatten().tolist()))

    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures", "resize.txt")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", out, "(%d arrays)" % len(lines))


if __name__ == "__main__":
    main()
