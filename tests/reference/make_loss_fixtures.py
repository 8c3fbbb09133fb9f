#!/usr/bin/env python3
"""Golden fixtures for losses/: values and input gradients from PyTorch, in float64.

Writes tests/reference/fixtures/losses.json. Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_loss_fixtures.py
The reference semantics are the peer model's (../shared/peers/torch_flowclas.py: lovasz_softmax,
info_nce), which follow the official FlowCLAS code; the variants the peer does not have (Lovasz
averaged over the present classes, the exact masked NLL) are restated here next to it. Each case
stores its inputs, the loss and d loss / d input (seed 1), tensors flattened row-major with shapes.
"""
import json
import math
import os
import sys

import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "shared", "peers"))
from torch_flowclas import info_nce, lovasz_grad, lovasz_softmax  # noqa: E402

OOD, VOID = 254, 255


def flat(t):
    return t.detach().reshape(-1).tolist()


def lovasz_softmax_f64(probas, labels, present_mean, ignore=VOID):
    """The peer's lovasz_softmax restated in float64 (the peer casts the ground truth to float32),
    with the Berman et al. variant: present_mean averages over the present classes instead of
    dividing by all classes [official]."""
    C = probas.shape[1]
    p = probas.permute(0, 2, 3, 1).reshape(-1, C)
    l = labels.reshape(-1)
    keep = l != ignore
    p, l = p[keep], l[keep]
    losses = []
    for c in range(C):
        fg = (l == c).double()
        if fg.sum() == 0:
            continue
        err = (fg - p[:, c]).abs()
        err_s, idx = torch.sort(err, descending=True)
        losses.append(torch.dot(err_s, lovasz_grad(fg[idx])))
    return torch.stack(losses).mean() if present_mean else torch.stack(losses).sum() / C


def check_against_peer(probas, labels):
    """The float64 restatement equals the peer's own function (run in float32)."""
    ours = lovasz_softmax_f64(probas, labels, False).item()
    peer = lovasz_softmax(probas.float(), labels, VOID).item()
    assert abs(ours - peer) < 1e-5, (ours, peer)


def segmentation_cases(g):
    B, K, H, W = 2, 4, 3, 5
    logits = torch.randn(B, K, H, W, generator=g, dtype=torch.float64) * 2
    labels = torch.randint(0, K - 1, (B, H, W), generator=g)  # class K-1 absent: normalisations differ
    labels[0, 0, :2] = VOID
    labels[1, 2, 3] = VOID
    cases = {}
    x = logits.clone().requires_grad_(True)
    loss = F.cross_entropy(x, labels, ignore_index=VOID)
    loss.backward()
    cases["cross_entropy"] = {"logits": flat(logits), "shape": [B, K, H, W], "labels": flat(labels),
                              "loss": loss.item(), "grad": flat(x.grad)}
    check_against_peer(F.softmax(logits, 1), labels)
    for name, fn in (("lovasz_num_classes", lambda p: lovasz_softmax_f64(p, labels, False)),
                     ("lovasz_present_classes", lambda p: lovasz_softmax_f64(p, labels, True))):
        x = logits.clone().requires_grad_(True)
        loss = fn(F.softmax(x, 1))
        loss.backward()
        cases[name] = {"logits": flat(logits), "shape": [B, K, H, W], "labels": flat(labels),
                       "loss": loss.item(), "grad": flat(x.grad)}
    return cases


def info_nce_case(g, with_background):
    """Rows R of 2 mix + 2 x_out images of 3 x 4 pixels, C' = 5; fixed sampled index sets."""
    n_mix, n_out, P, N, tau = 24, 24, 5, 3, 0.13
    rows = F.normalize(torch.randn(n_mix + n_out, P, generator=g, dtype=torch.float64), dim=1)
    perm_mix = torch.randperm(n_mix, generator=g)
    perm_out = torch.randperm(n_out, generator=g) + n_mix
    sets = {"mix_outlier": perm_mix[:N], "mix_inlier": perm_mix[N:2 * N],
            "out_object": perm_out[:N], "out_background": perm_out[N:2 * N] if with_background else perm_out[:0]}
    r = rows.clone().requires_grad_(True)
    anchors = torch.cat([r[sets["mix_outlier"]], r[sets["mix_inlier"]]])
    a_lab = torch.cat([torch.ones(N), torch.zeros(N)]).double()
    parts, labs = [anchors, r[sets["out_object"]]], [a_lab, torch.ones(N).double()]
    if with_background:
        parts.append(r[sets["out_background"]])
        labs.append(torch.zeros(N).double())
    loss = info_nce(anchors, a_lab, torch.cat(parts), torch.cat(labs), tau)
    loss.backward()
    out = {"rows": flat(rows), "shape": [n_mix + n_out, P], "tau": tau, "loss": loss.item(),
           "grad": flat(r.grad)}
    out.update({k: v.tolist() for k, v in sets.items()})
    return out


def nll_cases(g):
    """log_pz, logdet on a 3 x 4 grid; labels at 7 x 10 (cells that do not divide evenly)."""
    B, h, w, H, W, C = 2, 3, 4, 7, 10, 6
    log_pz = torch.randn(B, 1, h, w, generator=g, dtype=torch.float64) * 3 - 5
    logdet = torch.randn(B, 1, h, w, generator=g, dtype=torch.float64)
    labels = torch.randint(0, 19, (B, H, W), generator=g)
    labels[0, 2:5, 3:8] = OOD
    labels[1, :, :3] = VOID
    labels[1, 5:, 6:] = OOD
    grid = F.interpolate(labels[:, None].double(), size=(h, w), mode="nearest-exact")[:, 0].long()
    grid_tl = F.interpolate(labels[:, None].double(), size=(h, w), mode="nearest")[:, 0].long()
    inlier = ((grid != OOD) & (grid != VOID)).unsqueeze(1).double()
    n_pix = h * w
    cases = {}
    for name in ("official", "exact"):
        lp, ld = log_pz.clone().requires_grad_(True), logdet.clone().requires_grad_(True)
        if name == "official":  # the peer's train_step formula, on the downsampled mask
            nll_b = -((lp * inlier).sum((1, 2, 3)) + ld.sum((1, 2, 3)) * inlier.sum((1, 2, 3)) / n_pix)
        else:
            nll_b = -((lp + ld) * inlier).sum((1, 2, 3))
        loss = nll_b.mean()
        loss.backward()
        cases["nll_" + name] = {"loss": loss.item(), "grad_log_pz": flat(lp.grad), "grad_logdet": flat(ld.grad),
                                "nats_per_dim": nll_b.sum().item() / (C * inlier.sum().item())}
    common = {"log_pz": flat(log_pz), "logdet": flat(logdet), "grid_shape": [B, 1, h, w],
              "labels": flat(labels), "label_shape": [B, H, W], "channels": C,
              "labels_nearest_exact": flat(grid), "labels_nearest": flat(grid_tl)}
    for c in cases.values():
        c.update(common)
    return cases


def main():
    g = torch.Generator().manual_seed(2026)
    fixtures = {"torch": torch.__version__}
    fixtures.update(segmentation_cases(g))
    fixtures["info_nce_with_background"] = info_nce_case(g, True)
    fixtures["info_nce_without_background"] = info_nce_case(g, False)
    fixtures.update(nll_cases(g))
    path = os.path.join(HERE, "fixtures", "losses.json")
    with open(path, "w") as f:
        json.dump(fixtures, f, indent=1)
        f.write("\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
