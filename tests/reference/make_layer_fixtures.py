#!/usr/bin/env python3
"""Golden fixtures for layers/: one FlowCLAS flow block and the segmentation head, from PyTorch.

Writes tests/reference/fixtures/flow_block.json and seg_head.json. Run with Debian's python3-torch:
    python3 tests/reference/make_layer_fixtures.py
The modules are the PyTorch peer's (../shared/peers/torch_flowclas.py: FlowStep = Actnorm ->
permutation -> one-sided affine coupling with the residual GroupNorm subnet, clamp 2 tanh); every
weight is randomised (the zero-initialised last conv too, so the coupling is not the identity).
Everything runs in float64. Each fixture holds the parameters under the C++ model's names, the
input, the outputs, a cotangent and the gradients of <cotangent, outputs>.
"""
import json
import os
import sys

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "shared", "peers"))
import torch_flowclas as peer  # noqa: E402


def flat(t):
    return t.detach().reshape(-1).tolist()


def flow_block():
    torch.manual_seed(1)
    c, b, h, w = 6, 2, 3, 4
    step = peer.FlowStep(c, c - c // 2, 2.0, seed=3).double()
    step.initialised.fill_(1)
    with torch.no_grad():
        for p in step.parameters():
            p.copy_(torch.randn_like(p) * 0.4)
        step.subnet.n1.weight.add_(1.0)
        step.subnet.n2.weight.add_(1.0)
        step.subnet.n3.weight.add_(1.0)
    x = torch.randn(b, c, h, w, dtype=torch.float64, requires_grad=True)
    y, logdet = step(x)
    g_y, g_ld = torch.randn_like(y), torch.randn_like(logdet)
    (y * g_y).sum().backward(retain_graph=True)
    (logdet * g_ld).sum().backward()
    names = {"loc": "0.actnorm.b", "log_scale": "0.actnorm.log_s"}
    for sub in ("n1", "c1", "n2", "c2", "n3", "c3", "out"):
        for kind in ("weight", "bias"):
            names[f"subnet.{sub}.{kind}"] = f"0.coupling.subnet.{sub}.{kind}"
    params, grads = {}, {}
    for n, p in step.named_parameters():
        params[names[n]] = {"shape": list(p.shape), "values": flat(p)}
        grads[names[n]] = flat(p.grad)
    return {"channels": c, "shape": [b, c, h, w], "perm": step.perm.tolist(), "params": params,
            "x": flat(x), "y": flat(y), "logdet": flat(logdet), "g_y": flat(g_y), "g_logdet": flat(g_ld),
            "grad_x": flat(x.grad), "grad_params": grads, "torch": torch.__version__}


def seg_head():
    torch.manual_seed(2)
    c, k, b, h, w = 6, 4, 3, 4, 5
    model = peer.FlowCLAS(c, 1, c - c // 2, 4, k).double()
    seg = model.seg
    seg.train()
    with torch.no_grad():
        seg[1].weight.add_(torch.randn_like(seg[1].weight) * 0.3)
        seg[1].bias.add_(torch.randn_like(seg[1].bias) * 0.3)
    z = torch.randn(b, c, h, w, dtype=torch.float64, requires_grad=True)
    logits = seg(z)
    g = torch.randn_like(logits)
    (logits * g).sum().backward()
    names = {"0.weight": "conv1.weight", "0.bias": "conv1.bias", "1.weight": "bn.weight",
             "1.bias": "bn.bias", "3.weight": "conv2.weight", "3.bias": "conv2.bias"}
    params = {names[n]: {"shape": list(p.shape), "values": flat(p)} for n, p in seg.named_parameters()}
    grads = {names[n]: flat(p.grad) for n, p in seg.named_parameters()}
    return {"channels": c, "classes": k, "shape": [b, c, h, w], "params": params, "z": flat(z),
            "logits": flat(logits), "g": flat(g), "grad_z": flat(z.grad), "grad_params": grads,
            "running_mean": flat(seg[1].running_mean), "running_var": flat(seg[1].running_var),
            "torch": torch.__version__}


def main():
    out = os.path.join(HERE, "fixtures")
    for name, fx in (("flow_block.json", flow_block()), ("seg_head.json", seg_head())):
        with open(os.path.join(out, name), "w") as f:
            json.dump(fx, f)
        print("wrote", os.path.join(out, name))


if __name__ == "__main__":
    main()
