#!/usr/bin/env python3
"""Exports bench/torch_vit.py's DINOv2 ViT (the same module, the same weights file) to ONNX, for
ONNX Runtime's side of the ViT comparison in bench/compare_ort.py (bench/ort_peer.js runs it,
bench/vit_forward is ours on the same .pth).

  /usr/bin/python3 bench/torch_vit.py --model vits14 --write-random /tmp/vits14.pth
  /usr/bin/python3 bench/torch_vit_onnx.py --model vits14 --weights /tmp/vits14.pth \
      --out /tmp/vits14.onnx [--height 518 --width 1036 --opset 17]

The graph: input "image" 1 x 3 x H x W (float, already normalised: vit_forward's input), output
"features" 1 x D x H/14 x W/14, the last block's tokens without the final norm (vit_forward's
default tap, last_block). Shapes are fixed at export, like flowclas_export's graphs. torch 1.13's
exporter reaches opset 17 (LayerNormalization is an ONNX op from 17; GELU is exported as its Erf
form, which ONNX Runtime fuses back). The position embedding's bicubic resampling from the 37 x 37
grid depends only on the weights and the input size, so it is computed here, in eager PyTorch,
and the graph holds the result as a constant (torch 1.13 cannot trace F.interpolate with a
scale_factor tuple; vit_forward resamples in every forward, inside its timing). Checking the
export under ONNX Runtime is compare_ort.py's job; this script only writes it.
"""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_vit import PRESETS, Vit  # noqa: E402  (beside this file)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="vits14", choices=sorted(PRESETS))
    ap.add_argument("--weights", required=True, help="the .pth torch_vit.py --write-random wrote")
    ap.add_argument("--out", required=True)
    ap.add_argument("--height", type=int, default=518)
    ap.add_argument("--width", type=int, default=1036)
    ap.add_argument("--opset", type=int, default=17)
    a = ap.parse_args()
    if a.height % 14 or a.width % 14:
        sys.exit("--height and --width must be multiples of 14")
    d, depth, heads = PRESETS[a.model]
    model = Vit(d, depth, heads).eval()
    model.load_state_dict(torch.load(a.weights), strict=True)
    x = torch.zeros(1, 3, a.height, a.width)
    with torch.no_grad():
        pos = model.pos(a.height // 14, a.width // 14).detach()
        model.pos = lambda h, w: pos  # the instance's pos() now returns the constant
        torch.onnx.export(model, x, a.out, opset_version=a.opset, input_names=["image"],
                          output_names=["features"], do_constant_folding=True)
    print("%s: %s %dx%d opset %d, %d bytes" % (a.out, a.model, a.height, a.width, a.opset,
                                              os.path.getsize(a.out)), file=sys.stderr)


if __name__ == "__main__":
    main()
