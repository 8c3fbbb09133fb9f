#!/usr/bin/env python3
"""Times the ops of bench/conv2d_bench.cc and bench/matmul_bench.cc in PyTorch (CPU, 2 threads).

Same shapes, same work per iteration (forward, or forward + backward with a fixed seed gradient
for the input and the weight), float32. Prints one JSON object per line:
  {"op": "conv3x3_fwdbwd", "C": 192, "ms": 41.2, "cpu_ms": 80.1, "samples": [...]}
ms is the median wall time over --samples timed runs of --inner iterations each, after a warm-up;
cpu_ms the median CPU time of the whole process over the same runs (all threads, including
OpenMP's spin-waiting), which a busy machine disturbs less than the wall time.

  /usr/bin/python3 bench/torch_ops.py --ops conv3x3_fwdbwd --channels 192
"""
import argparse
import json
import statistics
import time

import torch
import torch.nn.functional as F

BATCH, HEIGHT, WIDTH = 4, 32, 64
CHANNELS = [128, 192, 256, 384]
OPS = ["conv3x3_fwd", "conv3x3_fwdbwd", "conv1x1_fwd", "conv1x1_fwdbwd", "matmul_pixels",
       "matmul_infonce"]


def make_op(op, c):
    """Returns a closure running one iteration of `op` at channel count c."""
    if op.startswith("conv"):
        k = 3 if op.startswith("conv3x3") else 1
        x = torch.randn(BATCH, c, HEIGHT, WIDTH, requires_grad=True)
        w = (0.05 * torch.randn(c, c, k, k)).requires_grad_()
        seed = torch.randn(BATCH, c, HEIGHT, WIDTH)
        if op.endswith("_fwd"):
            def run():
                with torch.no_grad():
                    F.conv2d(x, w, padding=k // 2)
        else:
            def run():
                y = F.conv2d(x, w, padding=k // 2)
                gx, gw = torch.autograd.grad(y, (x, w), seed)
        return run
    if op == "matmul_pixels":
        a = torch.randn(BATCH * HEIGHT * WIDTH, c, requires_grad=True)
        b = (0.05 * torch.randn(c, c)).requires_grad_()
        seed = torch.randn(BATCH * HEIGHT * WIDTH, c)
        transpose_b = False
    else:  # matmul_infonce: anchors (2N x C') @ contrast (4N x C')^T, N = 512
        a = torch.randn(2 * 512, c, requires_grad=True)
        b = (0.05 * torch.randn(4 * 512, c)).requires_grad_()
        seed = torch.randn(2 * 512, 4 * 512)
        transpose_b = True

    def run():
        y = a @ (b.t() if transpose_b else b)
        ga, gb = torch.autograd.grad(y, (a, b), seed)
    return run


def time_op(run, samples, inner, warmup):
    for _ in range(warmup):
        run()
    times, cpu = [], []
    for _ in range(samples):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(inner):
            run()
        times.append((time.perf_counter() - t0) / inner * 1e3)
        cpu.append((time.process_time() - c0) / inner * 1e3)
    return statistics.median(times), statistics.median(cpu), times


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ops", nargs="*", default=OPS, choices=OPS)
    p.add_argument("--channels", nargs="*", type=int, default=CHANNELS)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--samples", type=int, default=5)
    p.add_argument("--inner", type=int, default=1)
    p.add_argument("--warmup", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    for op in args.ops:
        for c in ([128] if op == "matmul_infonce" else args.channels):
            ms, cpu_ms, times = time_op(make_op(op, c), args.samples, args.inner, args.warmup)
            print(json.dumps({"op": op, "C": c, "ms": ms, "cpu_ms": cpu_ms, "samples": times,
                              "threads": torch.get_num_threads()}), flush=True)


if __name__ == "__main__":
    main()
