#!/usr/bin/env python3
"""Times our scoring and our ViT forward against ONNX Runtime on the same models, alternating.

Needs ONNX Runtime for Node (the npm package ships the CPU runtime for linux x64; its install
script fetches optional GPU binaries from a host that may be unreachable, hence --ignore-scripts):

  (cd bench && npm install --ignore-scripts onnxruntime-node)      # or --ort=DIR/node_modules

and the bench targets: BENCH=ON, then score_peer random_checkpoint vit_forward app_flowclas_export.

  /usr/bin/python3 bench/compare_ort.py                              # every configuration
  /usr/bin/python3 bench/compare_ort.py --configs cpu_official,vits14 --rounds 2 --iters 3 \\
      --ort /work/ort/node_modules

Configurations (--configs, comma-separated):
  <shape>_<flow>   shape cpu: the cpu preset's model, C = 256, L = 8, features 32 x 64 scored to
                   256 x 512 (ESPNetv2-Cityscapes' stride 8); shape paper: C = 768, L = 16,
                   37 x 74 scored to 518 x 1036 (a ViT/14's grid). flow: official | glow |
                   fastflow (steps = L) | simple (the official flow with --subnet=simple): every
                   flow flowclas_export can export. The model is bench/random_checkpoint's
                   (untrained, every parameter perturbed, Actnorms initialised), exported with
                   flowclas_export --chain_encoder=false (the paper shape's checkpoint records a
                   random ViT-B/14, 768 channels, as its encoder, which the export opens for the
                   input multiple). Ours: bench/score_peer in each --native mode:
                     features   the features alone in the process
                     encoder    --encoder (an OpenCV DNN encoder) also loaded and run once first
                   the GEMM backend our side used is its JSON's "gemm" (graph/ops/gemm.h).
  vits14, vitl14   the DINOv2 ViT forward at --vit-size: bench/torch_vit.py's random weights,
                   ours bench/vit_forward on the .pth, ONNX Runtime on bench/torch_vit_onnx.py's
                   export of the same module and weights (opset 17).
ONNX Runtime: bench/ort_peer.js on the .onnx, fed the input file our side wrote. Each round runs
both sides once (warm-up, then --iters timed runs each), the order reversed every other round;
per side the table keeps the minimum over rounds of the median time and the largest peak RSS
(ONNX Runtime's includes Node's own, about 50 MiB). Both sides write their outputs; the table's
difference is max |ours - ORT| over every output of the last round (for log p_Z also relative to
its largest magnitude, which reaches 1e3-1e4 nats on random models). Models, weights and exports
are written once into --work and reused.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PY = "/usr/bin/python3"

# name -> (C, L, feature h, w, score H, W)
SHAPES = {"cpu": (256, 8, 32, 64, 256, 512), "paper": (768, 16, 37, 74, 518, 1036)}
FLOWS = ("official", "glow", "fastflow", "simple")
VITS = ("vits14", "vitl14")


def flow_flags(flow, blocks):
    return {"official": [], "glow": ["--flow=glow"],
            "fastflow": ["--flow=fastflow(steps=%d)" % blocks], "simple": ["--subnet=simple"]}[flow]


def run(cmd, env, what):
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=env)
    except FileNotFoundError:
        sys.exit("%s: %s not found (our side: BENCH=ON, then build score_peer random_checkpoint "
                 "vit_forward app_flowclas_export; --build names the folder)" % (what, cmd[0]))
    if p.returncode != 0:
        sys.exit("%s failed (%d): %s\n%s" % (what, p.returncode, " ".join(cmd), p.stderr[-3000:]))
    for line in reversed(p.stdout.splitlines()):
        if line.strip().startswith("{"):
            return json.loads(line)
    return None


def once(path, cmd, env):
    """Runs cmd unless path exists (an artefact of an earlier run)."""
    if not os.path.exists(path):
        print("# writing " + path, file=sys.stderr)
        run(cmd, env, "preparing " + os.path.basename(path))
    return path


def max_diff(ours_prefix, ort_prefix, names):
    out = []
    for name in names:
        a = np.fromfile("%s.%s.f32" % (ours_prefix, name), np.float32)
        b = np.fromfile("%s.%s.f32" % (ort_prefix, name), np.float32)
        if a.shape != b.shape:
            sys.exit("%s: %d values ours, %d ONNX Runtime's" % (name, a.size, b.size))
        d = float(np.abs(a.astype(np.float64) - b).max())
        text = "%s %.2g" % (name, d)
        if name == "log_likelihood":
            text += " (%.2g rel)" % (d / max(float(np.abs(a).max()), 1.0))
        out.append(text)
    return ", ".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", default=",".join(
        ["%s_%s" % (s, f) for s in SHAPES for f in FLOWS] + list(VITS)))
    ap.add_argument("--native", default="features,encoder",
                    help="our scoring's modes: features, encoder (see above)")
    ap.add_argument("--encoder", default="espnetv2_s2.0_cityscapes",
                    help="the encoder spec of --native=encoder")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--iters", type=int, default=5, help="timed runs per side per round")
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--vit-size", default="518x1036", help="the ViT's input, H x W")
    ap.add_argument("--build", default=os.path.join(ROOT, "build"), help="our build folder")
    ap.add_argument("--ort", default="", help="node_modules holding onnxruntime-node "
                    "(default: ort_peer.js's search, bench/node_modules first)")
    ap.add_argument("--node", default="node")
    ap.add_argument("--work", default="/tmp/flowclas_ort_bench", help="models, exports, I/O")
    ap.add_argument("--shared-dir", default="",
                    help="$FLOWCLAS_SHARED_DIR for the encoders' model files (default: "
                    "the library's own search, ../shared beside the repository first)")
    a = ap.parse_args()
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
    if a.shared_dir:
        env["FLOWCLAS_SHARED_DIR"] = a.shared_dir
    os.makedirs(a.work, exist_ok=True)
    w = lambda name: os.path.join(a.work, name)  # noqa: E731
    b = lambda *p: os.path.join(a.build, *p)  # noqa: E731
    ort_cmd = [a.node, os.path.join(HERE, "ort_peer.js"), "--threads=%d" % a.threads,
               "--warmup=%d" % a.warmup, "--iters=%d" % a.iters] + (
                   ["--ort=" + a.ort] if a.ort else [])
    vit_h, vit_w = (int(v) for v in a.vit_size.split("x"))

    rows = []
    for config in a.configs.split(","):
        if config in VITS:
            weights = once(w(config + ".pth"), [PY, os.path.join(HERE, "torch_vit.py"), "--model",
                                                config, "--write-random", w(config + ".pth")], env)
            onnx = once(w("%s_%dx%d.onnx" % (config, vit_h, vit_w)),
                        [PY, os.path.join(HERE, "torch_vit_onnx.py"), "--model", config,
                         "--weights", weights, "--height", str(vit_h), "--width", str(vit_w),
                         "--out", w("%s_%dx%d.onnx" % (config, vit_h, vit_w))], env)
            ours = [b("bench", "vit_forward"), "--model=" + config, "--weights=" + weights,
                    "--height=%d" % vit_h, "--width=%d" % vit_w, "--threads=%d" % a.threads,
                    "--warmup=%d" % a.warmup, "--iters=%d" % a.iters,
                    "--input_out=" + w("in.f32"), "--outputs_out=" + w("ours")]
            cases = [("%s %dx%d" % (config, vit_h, vit_w), ours, onnx, ["features"])]
        else:
            shape, _, flow = config.partition("_")
            if shape not in SHAPES or flow not in FLOWS:
                sys.exit("unknown configuration %s (shapes %s, flows %s, or %s)" % (
                    config, ",".join(SHAPES), ",".join(FLOWS), ",".join(VITS)))
            c, blocks, fh, fw, sh, sw = SHAPES[shape]
            if shape == "paper":
                vitb = once(w("vitb14.pth"), [PY, os.path.join(HERE, "torch_vit.py"), "--model",
                                              "vitb14", "--write-random", w("vitb14.pth")], env)
                spec = "dinov2:vitb14:" + vitb
            else:
                spec = "espnetv2_s2.0_cityscapes"
            ckpt = once(w(config + ".bin"), [b("bench", "random_checkpoint"),
                                             "--out=" + w(config + ".bin"), "--channels=%d" % c,
                                             "--blocks=%d" % blocks, "--height=%d" % fh,
                                             "--width=%d" % fw, "--encoder=" + spec] +
                        flow_flags(flow, blocks), env)
            onnx = once(w(config + ".onnx"), [b("apps", "flowclas_export"), "--checkpoint=" + ckpt,
                                              "--out=" + w(config + ".onnx"),
                                              "--chain_encoder=false", "--height=%d" % sh,
                                              "--width=%d" % sw], env)
            ours = [b("bench", "score_peer"), "--checkpoint=" + ckpt, "--feature_height=%d" % fh,
                    "--feature_width=%d" % fw, "--height=%d" % sh, "--width=%d" % sw,
                    "--threads=%d" % a.threads, "--warmup=%d" % a.warmup,
                    "--iters=%d" % a.iters, "--input_out=" + w("in.f32"),
                    "--outputs_out=" + w("ours")]
            cases = []
            for mode in a.native.split(","):
                if mode not in ("features", "encoder"):
                    sys.exit("--native: unknown mode %s (features, encoder)" % mode)
                extra = ["--encoder=" + a.encoder] if mode == "encoder" else []
                label = "%s (%s)" % (config, "features" if not extra else "+" + a.encoder)
                cases.append((label, ours + extra, onnx, ["score", "log_likelihood"]))
        for label, ours_cmd, onnx, outputs in cases:
            theirs_cmd = ort_cmd + ["--model=" + onnx, "--input=" + w("in.f32"),
                                    "--outputs_out=" + w("ort")]
            mine, theirs = [], []
            for r in range(a.rounds):
                # Ours first on even rounds: round 0 writes the input ORT reads (the same file
                # every round, the input being fixed by the seed).
                if r % 2 == 0:
                    mine.append(run(ours_cmd, env, "ours"))
                    theirs.append(run(theirs_cmd, env, "ONNX Runtime"))
                else:
                    theirs.append(run(theirs_cmd, env, "ONNX Runtime"))
                    mine.append(run(ours_cmd, env, "ours"))
                ms = mine[-1]["ms"] if "ms" in mine[-1] else 1e3 * mine[-1]["forward_s"]
                print("# %s round %d: ours %.1f ms, ORT %.1f ms" % (label, r, ms, theirs[-1]["ms"]),
                      file=sys.stderr)
            o = min(x["ms"] if "ms" in x else 1e3 * x["forward_s"] for x in mine)
            t = min(x["ms"] for x in theirs)
            rows.append((label, o, t, o / t, max_diff(w("ours"), w("ort"), outputs),
                         max(x["peak_rss_mib"] for x in mine),
                         max(x["peak_rss_mib"] for x in theirs), mine[0]["gemm"]))
            os.remove(w("in.f32"))  # the next case's input has another shape
    print("| configuration (%d threads) | ours ms | ORT %s ms | ours/ORT | max abs diff | "
          "ours RSS MiB | ORT RSS MiB | ours GEMM |" % (a.threads, theirs[0]["ort"]))
    print("|---|---:|---:|---:|---|---:|---:|---|")
    for r in rows:
        print("| %s | %.1f | %.1f | %.2f | %s | %.0f | %.0f | %s |" % r)


if __name__ == "__main__":
    main()
