#!/usr/bin/env python3
"""Times the native DINOv2 ViT forward against the same module in Debian's PyTorch, alternating.

For each model, writes random weights once (bench/torch_vit.py --write-random, a torch.save .pth
both sides load), then runs build/bench/vit_forward (ours) and bench/torch_vit.py (the peer,
/usr/bin/python3) alternately --rounds times with the same --threads, input size and iteration
counts, and keeps per side the minimum over rounds of the median forward time and of the peak RSS.
GFLOP/s: the forward's GEMM FLOP (vit_forward's count) over the time; % of peak against
build/bench/fma_peak on --threads cores. Ratios are ours / torch (< 1: we are faster / smaller).

  python3 bench/compare_vit.py                          # vits14 and vitl14 at 518 x 1036
  python3 bench/compare_vit.py --models vits14 --rounds 3
"""
import argparse, json, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def run(cmd, threads):
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr[-2000:]))
    for line in reversed(p.stdout.splitlines()):
        if line.strip().startswith("{"):
            return json.loads(line)
    sys.exit("no JSON line from: %s" % " ".join(cmd))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default="vits14,vitl14")
    ap.add_argument("--height", type=int, default=518)
    ap.add_argument("--width", type=int, default=1036)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--iters", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--weights-dir", default="/tmp/flowclas_vit_bench")
    ap.add_argument("--ours", default=os.path.join(ROOT, "build", "bench", "vit_forward"))
    ap.add_argument("--fma-peak", default=os.path.join(ROOT, "build", "bench", "fma_peak"))
    a = ap.parse_args()
    peer = [ "/usr/bin/python3", os.path.join(HERE, "torch_vit.py")]
    peak = None
    if os.path.exists(a.fma_peak):
        fma = run([a.fma_peak], a.threads)
        peak = fma["gflops_1_thread"] * a.threads
        print("# fp32 FMA peak: %.1f GFLOP/s on %d threads (%s)" % (peak, a.threads, fma["isa"]),
              file=sys.stderr)
    os.makedirs(a.weights_dir, exist_ok=True)
    rows = []
    for model in a.models.split(","):
        w = os.path.join(a.weights_dir, model + ".pth")
        if not os.path.exists(w):
            subprocess.run(peer + ["--model", model, "--write-random", w], check=True)
        common = ["--height", str(a.height), "--width", str(a.width), "--threads", str(a.threads),
                  "--iters", str(a.iters), "--warmup", str(a.warmup)]
        ours_cmd = [a.ours, "--model=" + model, "--weights=" + w] + ["%s=%s" % (common[i], common[i + 1]) for i in range(0, len(common), 2)]
        peer_cmd = peer + ["--model", model, "--weights", w] + common
        ours, theirs = [], []
        for r in range(a.rounds):
            ours.append(run(ours_cmd, a.threads))
            theirs.append(run(peer_cmd, a.threads))
            print("# %s round %d: ours %.3f s, torch %.3f s" % (model, r, ours[-1]["forward_s"],
                                                              theirs[-1]["forward_s"]), file=sys.stderr)
        o = min(x["forward_s"] for x in ours)
        t = min(x["forward_s"] for x in theirs)
        orss = min(x["peak_rss_mib"] for x in ours)
        trss = min(x["peak_rss_mib"] for x in theirs)
        gflop = ours[0]["gflop"]
        rows.append((model, o, t, o / t, gflop / o, 100 * gflop / o / peak if peak else float("nan"),
                     gflop / t, orss, trss, abs(ours[0]["check"] - theirs[0]["check"])))
    print("| model | %dx%d | ours s | torch s | ours/torch | ours GFLOP/s | %% of peak | torch GFLOP/s "
          "| ours RSS MiB | torch RSS MiB | check diff |" % (a.height, a.width))
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print("| %s | | %.3f | %.3f | %.2f | %.1f | %.1f | %.1f | %.0f | %.0f | %.2g |" % r)


if __name__ == "__main__":
    main()
