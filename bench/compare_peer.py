#!/usr/bin/env python3
"""Times flowclas-cpp's training step against the PyTorch peer, alternating, and prints ratios.

For each configuration, runs build/bench/train_step_peer (ours) and
../shared/peers/torch_flowclas.py (the peer, with /usr/bin/python3) alternately --rounds times,
both with --threads N and the same flags, parses each side's JSON line and keeps, per side, the
minimum over rounds of each median (step, inference) and of the peak RSS. Ratios are ours / peer
(> 1 means we are slower or bigger). No environment is changed for either side except
OMP_NUM_THREADS (set to --threads for both).

  python3 bench/compare_peer.py                     # C=256 and C=384, L=8, B=4, 32x64
  python3 bench/compare_peer.py --paper --rounds 1  # plus C=768 L=16 B=1 37x74
  python3 bench/compare_peer.py --config 256,8,4,32,64 --iters 3
  python3 bench/compare_peer.py --modes stored,memory   # ours in both modes against one peer run

Achieved GFLOP/s: 6 x parameters x pixels per step (every parameter is, to 0.1 %, a conv weight
used once per pixel of the mix and outlier maps: 2 FLOP forward, 4 backward) over the step time;
the memory mode's extra forward pass is not counted (same useful work). The peak is build/bench/
fma_peak's measured fp32 FMA throughput on all --threads cores.

Ours runs in each of --modes: "stored" (activations kept for the backward pass) and "memory"
(--invertible_backward: the flow's activations rebuilt by inversion); one table row per mode.

--precisions f32,bf16 runs both sides in each precision: ours with --precision=bf16 (bf16
convolutions, f32 accumulation and weights), the peer under torch.autocast("cpu", bfloat16)
(bench/torch_autocast_peer.py); each row compares a precision with the peer's in the same one.
GFLOP/s count the same arithmetic in both; "% of peak" is of the f32 FMA peak.
"""
import argparse, json, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_OURS = os.path.join(ROOT, "build", "bench", "train_step_peer")
DEFAULT_FMA_PEAK = os.path.join(ROOT, "build", "bench", "fma_peak")
DEFAULT_PEER = os.path.join(ROOT, "..", "shared", "peers", "torch_flowclas.py")
AUTOCAST_PEER = os.path.join(HERE, "torch_autocast_peer.py")
DEFAULT_CONFIGS = [(256, 8, 4, 32, 64), (384, 8, 4, 32, 64)]
PAPER_CONFIG = (768, 16, 1, 37, 74)


def parse_config(text):
    parts = [int(p) for p in text.split(",")]
    if len(parts) != 5:
        raise argparse.ArgumentTypeError("--config wants C,L,B,H,W")
    return tuple(parts)


def run(cmd, threads, extra_env=None):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), **(extra_env or {}))
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr[-2000:]))
    for line in reversed(p.stdout.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    sys.exit("no JSON line from: %s\n%s" % (" ".join(cmd), p.stdout[-2000:]))


def best(results):
    return {"train_step_s": min(r["train_step_s"] for r in results),
            "infer_s": min(r["infer_s"] for r in results),
            "peak_rss_mib": min(r["peak_rss_mib"] for r in results),
            "params": results[0]["params"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ours", default=DEFAULT_OURS, help="the train_step_peer binary")
    ap.add_argument("--peer", default=DEFAULT_PEER, help="torch_flowclas.py")
    ap.add_argument("--python", default="/usr/bin/python3", help="interpreter for the peer")
    ap.add_argument("--config", type=parse_config, action="append",
                    help="C,L,B,H,W (repeatable; replaces the defaults)")
    ap.add_argument("--paper", action="store_true", help="also C=768 L=16 B=1 37x74")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--modes", default="stored",
                    help="our modes, comma-separated: stored, memory (--invertible_backward)")
    ap.add_argument("--precisions", default="f32",
                    help="comma-separated: f32, bf16 (ours --precision=bf16, the peer autocast)")
    ap.add_argument("--fma-peak", default=DEFAULT_FMA_PEAK, help="the fma_peak binary")
    ap.add_argument("--json", help="also write every raw result here")
    a = ap.parse_args()
    if not os.path.exists(a.ours):
        sys.exit("no %s: build the train_step_peer target (or pass --ours)" % a.ours)
    configs = list(a.config or DEFAULT_CONFIGS)
    if a.paper:
        configs.append(PAPER_CONFIG)

    peak = None
    if os.path.exists(a.fma_peak):
        fma = run([a.fma_peak], a.threads)
        peak = fma["gflops_1_thread"] * a.threads
        print("# fp32 FMA peak: %.1f GFLOP/s per thread (%s), %.1f on %d threads" %
              (fma["gflops_1_thread"], fma["isa"], peak, a.threads), file=sys.stderr)
    rows, raw = [], []
    for (C, L, B, H, W) in configs:
        flags = ["--channels", str(C), "--steps", str(L), "--batch", str(B), "--height", str(H),
                 "--width", str(W), "--iters", str(a.iters), "--threads", str(a.threads)]
        modes, precisions = a.modes.split(","), a.precisions.split(",")
        ours = [(m, p) for p in precisions for m in modes]
        peers = [("peer", p) for p in precisions]
        results = {side: [] for side in ours + peers}
        for r in range(a.rounds):
            # Alternate which side goes first, so slow drift of the machine hits both alike.
            order = [((m, p), [a.ours] + flags + ["--precision=" + p] +
                      (["--invertible_backward"] if m == "memory" else [])) for m, p in ours]
            order += [(("peer", p), [a.python, a.peer if p == "f32" else AUTOCAST_PEER] + flags)
                      for _, p in peers]
            if r % 2:
                order.reverse()
            for side, cmd in order:
                print("# C=%d L=%d B=%d %dx%d round %d: %s %s" % (C, L, B, H, W, r + 1, *side),
                      file=sys.stderr, flush=True)
                res = run(cmd, a.threads, {"FLOWCLAS_TORCH_PEER": a.peer})
                results[side].append(res)
                raw.append(dict(res, side="%s %s" % side, round=r))
        for m, p in ours:
            rows.append(("C=%d L=%d B=%d %dx%d %s %s" % (C, L, B, H, W, m, p),
                         best(results[(m, p)]), best(results[("peer", p)]), 6.0 * 2 * B * H * W))

    head = ("config", "ours step s", "peer step s", "ratio", "ours infer s", "peer infer s", "ratio",
            "ours RSS MiB", "peer RSS", "ratio", "ours GFLOP/s", "% of peak", "params ours/peer")
    table = [head]
    for name, o, p, flop_per_param in rows:
        gflops = flop_per_param * o["params"] / o["train_step_s"] / 1e9
        table.append((
            name,
            "%.3f" % o["train_step_s"], "%.3f" % p["train_step_s"],
            "%.2f" % (o["train_step_s"] / p["train_step_s"]),
            "%.4f" % o["infer_s"], "%.4f" % p["infer_s"], "%.2f" % (o["infer_s"] / p["infer_s"]),
            "%.0f" % o["peak_rss_mib"], "%.0f" % p["peak_rss_mib"],
            "%.2f" % (o["peak_rss_mib"] / p["peak_rss_mib"]),
            "%.1f" % gflops, "%.0f" % (100 * gflops / peak) if peak else "-",
            "%d/%d%s" % (o["params"], p["params"], "" if o["params"] == p["params"] else " DIFFER")))
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    for k, row in enumerate(table):
        print("  ".join(cell.rjust(w) if k and i else cell.ljust(w) for i, (cell, w) in enumerate(zip(row, widths))))
    print("(per side: min over %d rounds of each median of %d iterations; ratio = ours / peer; %d threads)"
          % (a.rounds, a.iters, a.threads))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(raw, f, indent=1)


if __name__ == "__main__":
    main()
