#!/usr/bin/env python3
"""Golden fixture for optim/: a short AdamW + one-cycle schedule trajectory from PyTorch.

Writes tests/reference/fixtures/adamw_schedule.json. Run with Debian's python3-torch:
    python3 tests/reference/make_optim_fixtures.py
Two parameters (one with weight decay, one without), a deterministic gradient g = 2 (p - target)
+ 0.1 sin(3 p), the official FlowCLAS schedule (OneCycleLR phases: linear warm-up over 30% of the
steps from max_lr / 25, cosine down to max_lr / 2.5e5, beta1 0.95 -> 0.85 -> 0.95), in float64.
"""
import json
import math
import os

import torch


def official_schedule(total, max_lr):
    """lr and beta1 per step of the official scheduler: a OneCycleLR whose warm-up phase is linear
    and whose decay phase is cosine. Read off torch's own OneCycleLR with each strategy."""
    curves = {}
    for strategy in ("linear", "cos"):
        opt = torch.optim.AdamW([torch.nn.Parameter(torch.zeros(1))], lr=max_lr)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=max_lr, total_steps=total, pct_start=0.3,
                                                    anneal_strategy=strategy, div_factor=25.0,
                                                    final_div_factor=1e4, base_momentum=0.85, max_momentum=0.95)
        lrs, b1s = [], []
        for k in range(total):
            lrs.append(opt.param_groups[0]["lr"])
            b1s.append(opt.param_groups[0]["betas"][0])
            opt.step()
            if k < total - 1:
                sched.step()
        curves[strategy] = (lrs, b1s)
    warm_end = 0.3 * total - 1
    pick = lambda k: "linear" if k <= warm_end else "cos"
    return [(curves[pick(k)][0][k], curves[pick(k)][1][k]) for k in range(total)]


def main():
    torch.manual_seed(0)
    total, max_lr = 20, 0.05
    p_decay = torch.nn.Parameter(torch.randn(2, 3, dtype=torch.float64))
    p_plain = torch.nn.Parameter(torch.randn(4, dtype=torch.float64))
    target_decay = torch.randn(2, 3, dtype=torch.float64)
    target_plain = torch.randn(4, dtype=torch.float64)
    init = {"decay": p_decay.detach().flatten().tolist(), "plain": p_plain.detach().flatten().tolist(),
            "target_decay": target_decay.flatten().tolist(), "target_plain": target_plain.flatten().tolist()}
    opt = torch.optim.AdamW([{"params": [p_decay], "weight_decay": 1e-2},
                             {"params": [p_plain], "weight_decay": 0.0}], lr=max_lr, betas=(0.95, 0.999), eps=1e-8)
    steps = []
    for k, (lr, b1) in enumerate(official_schedule(total, max_lr)):
        for g in opt.param_groups:
            g["lr"] = lr
            g["betas"] = (b1, 0.999)
        opt.zero_grad()
        for p, t in ((p_decay, target_decay), (p_plain, target_plain)):
            p.grad = 2 * (p.detach() - t) + 0.1 * torch.sin(3 * p.detach())
        opt.step()
        steps.append({"lr": lr, "beta1": b1, "decay": p_decay.detach().flatten().tolist(),
                      "plain": p_plain.detach().flatten().tolist()})
    out = {"total_steps": total, "max_lr": max_lr, "weight_decay": 1e-2, "init": init, "steps": steps,
           "torch": torch.__version__}
    path = os.path.join(os.path.dirname(__file__), "fixtures", "adamw_schedule.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print("wrote", path)


if __name__ == "__main__":
    main()
