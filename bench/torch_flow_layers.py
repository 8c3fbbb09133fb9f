#!/usr/bin/env python3
"""Times one flow layer's forward + backward in PyTorch, as bench/flow_layer_peer does ours.

The layers are the PyTorch ones the golden fixtures were made with (tests/reference/make_*_
fixtures.py, each following its authors' code line by line), run in float32; the official block
is the PyTorch peer's (../shared/peers/torch_flowclas.py FlowStep). Same work per iteration as
ours: x ~ N(0, 1) of B x C x H x W, parameters moved off their initial values by N(0, 0.05), the
loss sum(y * g) + sum(logdet * v), its backward to x and every parameter. Prints one JSON line:
  {"layer": "invconv", "C": 256, ..., "ms": 41.2, "samples": [...]}
ms: the median wall time over --iters timed passes after one warm-up.

  /usr/bin/python3 bench/torch_flow_layers.py --layer invconv --channels 256 --batch 8
"""
import argparse
import json
import os
import sys
import time

import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "reference"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "shared", "peers"))
import make_all_in_one_fixtures as freia  # noqa: E402
import make_invconv_fixtures as glow  # noqa: E402
import make_spline_fixtures as nsf  # noqa: E402
import torch_flowclas as peer  # noqa: E402

# The fixture scripts compute in float64 (they set it as the default): the timing is float32's.
torch.set_default_dtype(torch.float32)
glow.DTYPE = torch.float32


class InvConv(torch.nn.Module):
    """Glow's LU 1x1 convolution (make_invconv_fixtures.py, after openai/glow model.py), with W
    applied as the 1x1 conv of kernel W^T that Glow's HWIO conv2d is."""

    def __init__(self, c):
        super().__init__()
        w0 = torch.linalg.qr(torch.randn(c, c))[0]
        p, l, u = torch.linalg.lu(w0)
        s = torch.diagonal(u)
        self.register_buffer("p", p)
        self.register_buffer("sign_s", torch.sign(s))
        self.l = torch.nn.Parameter(l)
        self.u = torch.nn.Parameter(torch.triu(u, 1))
        self.log_s = torch.nn.Parameter(torch.log(torch.abs(s)))

    def forward(self, x):
        w, _ = glow.glow_weights(self.p, self.l, self.u, self.sign_s, self.log_s)
        c = w.shape[0]
        y = F.conv2d(x, w.t().reshape(c, c, 1, 1))
        return y, self.log_s.sum().expand(x.shape[0], 1, x.shape[2], x.shape[3])


class AllInOne(torch.nn.Module):
    """FrEIA's AllInOneBlock with FastFlow's conv subnet (make_all_in_one_fixtures.py)."""

    def __init__(self, c, kernel):
        super().__init__()
        self.block = freia.AllInOneBlock(
            c, lambda i, o: freia.subnet_conv(i, o, kernel, 1.0), affine_clamping=2.0).float()

    def forward(self, x):
        y, _, log_jac_map = self.block(x)
        return y, log_jac_map


class SplineCoupling(torch.nn.Module):
    """nflows' rational-quadratic spline coupling with the residual subnet
    (make_spline_fixtures.py's coupling, after nflows line by line), K bins, bound 3."""

    def __init__(self, c, bins):
        super().__init__()
        self.bins = bins
        c1 = c - c // 2
        self.subnet = nsf.ResidualSubnet(c1, (c // 2) * (3 * bins - 1))

    def forward(self, x):
        return nsf.coupling(self.subnet, x, self.bins, 3.0, inverse=False)


class OfficialBlock(torch.nn.Module):
    """The PyTorch peer's flow step: Actnorm, permutation, affine coupling (residual subnet)."""

    def __init__(self, c):
        super().__init__()
        self.step = peer.FlowStep(c, c - c // 2, 2.0, seed=0)

    def forward(self, x):
        return self.step(x)


LAYERS = {
    "invconv": InvConv,
    "all_in_one_k3": lambda c: AllInOne(c, 3),
    "all_in_one_k1": lambda c: AllInOne(c, 1),
    "spline_coupling_k8": lambda c: SplineCoupling(c, 8),
    "official_block": OfficialBlock,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layer", choices=sorted(LAYERS), required=True)
    ap.add_argument("--channels", type=int, default=256)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--height", type=int, default=32)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    layer = LAYERS[a.layer](a.channels)
    shape = (a.batch, a.channels, a.height, a.width)
    x = torch.randn(*shape)
    with torch.no_grad():
        layer(x)  # the official block's Actnorm initialises on its first call
        for p in layer.parameters():
            p.add_(0.05 * torch.randn_like(p))
    g = torch.randn(*shape)
    v = torch.randn(a.batch, 1, a.height, a.width)
    ms = []
    for it in range(a.iters + 1):
        layer.zero_grad(set_to_none=True)
        xi = x.clone().requires_grad_()
        start = time.perf_counter()
        y, logdet = layer(xi)
        ((y * g).sum() + (logdet * v).sum()).backward()
        if it > 0:
            ms.append(1e3 * (time.perf_counter() - start))
    print(json.dumps({"layer": a.layer, "C": a.channels, "B": a.batch, "H": a.height,
                      "W": a.width, "threads": torch.get_num_threads(),
                      "ms": sorted(ms)[len(ms) // 2], "samples": [round(m, 3) for m in ms]}))


if __name__ == "__main__":
    main()
