#!/usr/bin/env python3
"""Our Conv2d / MatMul against PyTorch's on this machine, interleaved, as one table.

Runs bench/conv2d_bench and bench/matmul_bench (Google Benchmark, from a build with
-DFLOWCLAS_BUILD_BENCH=ON) and bench/torch_ops.py (Debian's python3-torch, 2 threads) in turns:
for every repetition and every op, ours then torch. The machine is shared, so single timings are
noisy; the table reports medians over the repetitions (and the minima, the least-disturbed runs).

  /usr/bin/python3 bench/compare_ops.py --build build-conv --reps 5
  /usr/bin/python3 bench/compare_ops.py --build build-conv --ops conv3x3_fwdbwd --channels 192

Both sides run with glibc's malloc told to keep freed memory (GLIBC_TUNABLES below; --no-malloc-
tuning turns that off): every op returns fresh multi-megabyte tensors, and when glibc hands them
back to the kernel each iteration pays ~5000 page faults, which on this VM cost more than a 1x1
conv's arithmetic. A training app should do the same (mallopt(M_MMAP_THRESHOLD / M_TRIM_THRESHOLD)).

OpenBLAS 0.3.21 does not know Zen 4/5 and would run its AVX2 kernels there; graph/ops/gemm.cc asks
for the AVX-512 ones unless $OPENBLAS_CORETYPE is already set (this machine's environment sets it
to Haswell). --openblas-coretype (default: SkylakeX when the CPU has AVX-512, else untouched) sets
it for both sides (torch's matmul goes to the same OpenBLAS; its convolutions to oneDNN).

Columns: op, shape, ours ms (default GEMM backend), torch ms, ours/torch (wall-time medians), our
GFLOP/s, the ratio of the minima, and the ratio of process CPU times (all threads; a busy machine
disturbs it less, though torch's OpenMP threads count their spin-waiting); with --eigen also the
Eigen reference path's time. --threads sets both sides' thread count (FLOWCLAS_NUM_THREADS for ours).
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ENV = dict(os.environ)  # the environment both sides run in (set in main)
BATCH, HEIGHT, WIDTH = 4, 32, 64
MALLOC_TUNABLES = "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296"
OPS = {  # op -> (benchmark binary, benchmark function)
    "conv3x3_fwd": ("conv2d_bench", "BM_Conv3x3Fwd"),
    "conv3x3_fwdbwd": ("conv2d_bench", "BM_Conv3x3FwdBwd"),
    "conv1x1_fwd": ("conv2d_bench", "BM_Conv1x1Fwd"),
    "conv1x1_fwdbwd": ("conv2d_bench", "BM_Conv1x1FwdBwd"),
    "matmul_pixels": ("matmul_bench", "BM_MatMulPixels"),
    "matmul_infonce": ("matmul_bench", "BM_MatMulInfoNce"),
}


def channels_for(op, channels):
    return [128] if op == "matmul_infonce" else channels


def shape_of(op, c):
    if op.startswith("conv"):
        k = 3 if op.startswith("conv3x3") else 1
        return f"{BATCH}x{c}x{HEIGHT}x{WIDTH} k{k} ->{c}"
    if op == "matmul_pixels":
        return f"{BATCH * HEIGHT * WIDTH}x{c} @ {c}x{c}"
    return f"1024x{c} @ (2048x{c})^T"


def run_ours(build, op, channels, blas, min_time, threads):
    binary, name = OPS[op]
    path = os.path.join(build, "bench", binary)
    cs = "|".join(str(c) for c in channels)
    cmd = [path, f"--benchmark_filter=^{name}/C:({cs})/blas:{blas}/",
           "--benchmark_format=json", f"--benchmark_min_time={min_time}"]
    env = dict(ENV, FLOWCLAS_NUM_THREADS=str(threads))
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("error_occurred"):
            sys.exit(f"{b['name']}: {b.get('error_message')}")
        c = int(re.search(r"/C:(\d+)/", b["name"]).group(1))
        assert b["time_unit"] == "ms"
        result[c] = (b["real_time"], b["GFLOP/s"], b.get("label", ""), b["cpu_time"])
    return result


def run_torch(op, channels, samples, threads):
    cmd = [sys.executable, os.path.join(HERE, "torch_ops.py"), "--ops", op, "--channels",
           *map(str, channels), "--samples", str(samples), "--threads", str(threads)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=ENV).stdout
    return {r["C"]: (r["ms"], r["cpu_ms"]) for r in map(json.loads, out.splitlines())}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.path.join(HERE, "..", "build"),
                   help="build directory holding bench/conv2d_bench and bench/matmul_bench")
    p.add_argument("--ops", nargs="*", default=list(OPS), choices=list(OPS))
    p.add_argument("--channels", nargs="*", type=int, default=[128, 192, 256, 384])
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--min-time", type=float, default=0.3, help="Google Benchmark seconds per run")
    p.add_argument("--torch-samples", type=int, default=3, help="timed torch runs per repetition")
    p.add_argument("--eigen", action="store_true", help="also time the Eigen reference path")
    p.add_argument("--threads", type=int, default=2, help="threads for both ours and torch")
    avx512 = "avx512f" in open("/proc/cpuinfo").read()
    p.add_argument("--openblas-coretype", default="SkylakeX" if avx512 else None,
                   help="OPENBLAS_CORETYPE for both sides ('' keeps the environment's)")
    p.add_argument("--no-malloc-tuning", action="store_true",
                   help="run both sides with glibc's default malloc settings")
    args = p.parse_args()
    global ENV
    ENV = dict(os.environ)
    if not args.no_malloc_tuning:
        ENV["GLIBC_TUNABLES"] = MALLOC_TUNABLES
    if args.openblas_coretype:
        ENV["OPENBLAS_CORETYPE"] = args.openblas_coretype

    ours, eigen, torch = {}, {}, {}
    backend = ""
    for rep in range(args.reps):
        for op in args.ops:
            cs = channels_for(op, args.channels)
            for c, (ms, gflops, label, cpu) in run_ours(args.build, op, cs, 1, args.min_time,
                                                        args.threads).items():
                ours.setdefault((op, c), []).append((ms, gflops, cpu))
                backend = label
            if args.eigen:
                for c, (ms, *_) in run_ours(args.build, op, cs, 0, args.min_time,
                                            args.threads).items():
                    eigen.setdefault((op, c), []).append(ms)
            for c, (ms, cpu) in run_torch(op, cs, args.torch_samples, args.threads).items():
                torch.setdefault((op, c), []).append((ms, cpu))
        print(f"repetition {rep + 1}/{args.reps} done", file=sys.stderr, flush=True)

    header = ["op", "shape", "ours ms", "torch ms", "ours/torch", "our GFLOP/s", "min ours/torch",
              "cpu ours/torch"]
    if args.eigen:
        header.insert(4, "eigen ms")
    rows = []
    for op in args.ops:
        for c in channels_for(op, args.channels):
            o_runs, t_runs = ours[(op, c)], torch[(op, c)]
            o = statistics.median(r[0] for r in o_runs)
            t = statistics.median(r[0] for r in t_runs)
            g = statistics.median(r[1] for r in o_runs)
            o_min, t_min = min(r[0] for r in o_runs), min(r[0] for r in t_runs)
            o_cpu = statistics.median(r[2] for r in o_runs)
            t_cpu = statistics.median(r[1] for r in t_runs)
            row = [op, shape_of(op, c), f"{o:.2f}", f"{t:.2f}", f"{o / t:.2f}", f"{g:.1f}",
                   f"{o_min / t_min:.2f}", f"{o_cpu / t_cpu:.2f}"]
            if args.eigen:
                row.insert(4, f"{statistics.median(eigen[(op, c)]):.2f}")
            rows.append(row)
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(x.ljust(w) for x, w in zip(r, widths)) + " |"
    print(f"ours: GEMM backend {backend}; {args.threads} threads each; medians over {args.reps} "
          f"interleaved repetitions; malloc tuning {'off' if args.no_malloc_tuning else 'on'}; "
          f"OPENBLAS_CORETYPE={ENV.get('OPENBLAS_CORETYPE', '(unset)')}")
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))


if __name__ == "__main__":
    main()
