#!/usr/bin/env python3
"""The DINOv2 ViT forward in PyTorch, timed: the peer of bench/vit_forward.cc (compare_vit.py).

The module is DINOv2's vision_transformer.py structure written out (patch embedding, class token,
bicubic position resampling with offset 0.1, pre-norm blocks with LayerNorm 1e-6, Attention as
DINOv2's non-xformers path: q * scale, q @ k^T, softmax, @ v; LayerScale; MLP with exact GELU),
loading the same state dict as ours with strict=True. Rein: --rein adds the LoRAReins update
after each block. Prints one JSON line like vit_forward.

  /usr/bin/python3 bench/torch_vit.py --model vits14 --weights /tmp/vits14.pth --threads 2
  /usr/bin/python3 bench/torch_vit.py --model vits14 --write-random /tmp/vits14.pth
"""
import argparse
import json
import math
import resource
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

PRESETS = {"vits14": (384, 12, 6), "vitb14": (768, 12, 12), "vitl14": (1024, 24, 16)}


class Attention(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.heads, self.scale = heads, (d // heads) ** -0.5
        self.qkv = nn.Linear(d, 3 * d)
        self.proj = nn.Linear(d, d)

    def forward(self, x):
        b, n, c = x.shape
        qkv = self.qkv(x).reshape(b, n, 3, self.heads, c // self.heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * self.scale, qkv[1], qkv[2]
        a = (q @ k.transpose(-2, -1)).softmax(dim=-1)
        return self.proj((a @ v).transpose(1, 2).reshape(b, n, c))


class LayerScale(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.gamma = nn.Parameter(torch.full((d,), 1e-5))

    def forward(self, x):
        return x * self.gamma


class Mlp(nn.Module):
    def __init__(self, d, hid):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(d, hid), nn.Linear(hid, d)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x)))


class Block(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.norm1, self.attn, self.ls1 = nn.LayerNorm(d, eps=1e-6), Attention(d, heads), LayerScale(d)
        self.norm2, self.mlp, self.ls2 = nn.LayerNorm(d, eps=1e-6), Mlp(d, 4 * d), LayerScale(d)

    def forward(self, x):
        x = x + self.ls1(self.attn(self.norm1(x)))
        return x + self.ls2(self.mlp(self.norm2(x)))


class PatchEmbed(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.proj = nn.Conv2d(3, d, 14, 14)

    def forward(self, x):
        return self.proj(x).flatten(2).transpose(1, 2)


class Vit(nn.Module):
    def __init__(self, d, depth, heads, grid=37):
        super().__init__()
        self.patch_embed = PatchEmbed(d)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, d))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + grid * grid, d))
        self.mask_token = nn.Parameter(torch.zeros(1, d))
        self.blocks = nn.ModuleList([Block(d, heads) for _ in range(depth)])
        self.norm = nn.LayerNorm(d, eps=1e-6)
        self.grid = grid

    def pos(self, h, w):
        if h * w == self.grid ** 2 and h == w:
            return self.pos_embed
        pe = self.pos_embed.float()
        g = pe[:, 1:].reshape(1, self.grid, self.grid, -1).permute(0, 3, 1, 2)
        g = F.interpolate(g, mode="bicubic", antialias=False,
                          scale_factor=((h + 0.1) / self.grid, (w + 0.1) / self.grid))
        return torch.cat([pe[:, :1], g.permute(0, 2, 3, 1).reshape(1, h * w, -1)], dim=1)

    def forward(self, x):
        b, _, hh, ww = x.shape
        t = self.patch_embed(x)
        t = torch.cat([self.cls_token.expand(b, -1, -1), t], dim=1) + self.pos(hh // 14, ww // 14)
        for blk in self.blocks:
            t = blk(t)
        return t[:, 1:].transpose(1, 2).reshape(b, -1, hh // 14, ww // 14)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="vits14")
    ap.add_argument("--weights", default="")
    ap.add_argument("--write-random", default="", help="write random weights here and exit")
    ap.add_argument("--height", type=int, default=518)
    ap.add_argument("--width", type=int, default=1036)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--iters", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    d, depth, heads = PRESETS[a.model]
    model = Vit(d, depth, heads).eval()
    if a.write_random:
        torch.manual_seed(0)
        with torch.no_grad():
            for name, p in model.named_parameters():
                p.copy_(torch.randn_like(p) * (0.02 if p.dim() > 1 else 0.1) +
                        (1.0 if name.endswith("norm1.weight") or name.endswith("norm2.weight") else 0.0))
        torch.save(model.state_dict(), a.write_random)
        return
    model.load_state_dict(torch.load(a.weights), strict=True)
    # The same input as vit_forward: sin(0.37 (y W + x) + 1.3 c) * 1.5.
    pix = torch.arange(a.height * a.width, dtype=torch.float64).reshape(a.height, a.width)
    x = torch.stack([torch.sin(0.37 * pix + 1.3 * c) * 1.5 for c in range(3)]).unsqueeze(0).float()
    times = []
    with torch.no_grad():
        for i in range(a.warmup + a.iters):
            t0 = time.perf_counter()
            f = model(x)
            s = time.perf_counter() - t0
            if i >= a.warmup:
                times.append(s)
    times.sort()
    print(json.dumps({"side": "torch", "model": a.model, "forward_s": times[len(times) // 2],
                      "min_s": times[0], "torch": torch.__version__, "threads": torch.get_num_threads(),
                      "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      "check": float(f.reshape(-1)[0] + f.reshape(-1)[-1])}))


if __name__ == "__main__":
    main()
