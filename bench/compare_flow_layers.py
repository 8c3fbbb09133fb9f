#!/usr/bin/env python3
"""Each flow layer's forward + backward, ours against PyTorch's, alternating, as one table.

For every round and every layer: build/bench/flow_layer_peer (ours, the layer as a flow spec),
then bench/torch_flow_layers.py (Debian's python3-torch, the same layer as the fixtures compute
it), same shapes, same threads, float32. Each side reports the median of --iters passes; the
table keeps, per side, the median and the minimum of those over the rounds (the machine is
shared: the minimum is the least-disturbed run), and the ratio ours / torch of each. Both sides
run with glibc's malloc told to keep freed memory (bench/compare_ops.py says why: otherwise each
pass pays thousands of page faults on its fresh multi-megabyte tensors; ours sets the same itself,
graph/process_setup.h); --no-malloc-tuning leaves PyTorch's malloc as it is.

  /usr/bin/python3 bench/compare_flow_layers.py --build build-bench --rounds 3
  /usr/bin/python3 bench/compare_flow_layers.py --layers invconv --channels 256 --batch 8
"""
import argparse
import json
import os
import statistics
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
MALLOC_TUNABLES = "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296"
ROOT = os.path.dirname(HERE)
# name -> (our flow spec, torch_flow_layers.py's layer)
LAYERS = {
    "invconv": ("invconv", "invconv"),
    "all_in_one_k3": ("all_in_one(kernel=3)", "all_in_one_k3"),
    "all_in_one_k1": ("all_in_one(kernel=1)", "all_in_one_k1"),
    "spline_coupling_k8": ("spline_coupling(bins=8, bound=3)", "spline_coupling_k8"),
    "official_block": ("actnorm, permute, affine_coupling", "official_block"),
}


def run(cmd, env):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])["ms"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--layers", default=",".join(LAYERS))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--channels", type=int, default=256)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--height", type=int, default=32)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--no-malloc-tuning", action="store_true")
    a = ap.parse_args()
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
    if not a.no_malloc_tuning:
        env["GLIBC_TUNABLES"] = MALLOC_TUNABLES
    shape = [f"--channels={a.channels}", f"--batch={a.batch}", f"--height={a.height}",
             f"--width={a.width}", f"--iters={a.iters}", f"--threads={a.threads}"]
    names = a.layers.split(",")
    times = {n: ([], []) for n in names}
    for _ in range(a.rounds):
        for n in names:
            spec, torch_layer = LAYERS[n]
            times[n][0].append(run([os.path.join(a.build, "bench", "flow_layer_peer"),
                                    f"--layer={spec}"] + shape, env))
            times[n][1].append(run(["/usr/bin/python3", os.path.join(HERE, "torch_flow_layers.py"),
                                    f"--layer={torch_layer}"] + shape, env))
    print(f"B={a.batch} C={a.channels} {a.height}x{a.width}, {a.threads} threads, float32, "
          f"forward + backward, {a.rounds} alternating rounds of {a.iters} passes\n")
    print("| layer | ours ms (median / min) | PyTorch ms (median / min) | ours / PyTorch "
          "(median / min) |")
    print("|---|---:|---:|---:|")
    for n in names:
        ours, theirs = times[n]
        mo, mt = statistics.median(ours), statistics.median(theirs)
        print(f"| {n} (`{LAYERS[n][0]}`) | {mo:.1f} / {min(ours):.1f} | {mt:.1f} / "
              f"{min(theirs):.1f} | {mo / mt:.2f} / {min(ours) / min(theirs):.2f} |")


if __name__ == "__main__":
    main()
