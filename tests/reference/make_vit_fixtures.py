#!/usr/bin/env python3
"""Golden fixtures for the DINOv2 ViT + Rein encoder and the weight-file readers.

Writes tests/reference/fixtures/vit/ (a few hundred KB in all). Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_vit_fixtures.py

The model below is written from ../shared/docs/dinov2-rein.md (DINOv2's vision_transformer.py
computations: patch embedding, class and register tokens, both position-embedding resampling modes,
pre-norm blocks with LayerScale and exact GELU, final norm; Rein's LoRAReins update after each
block). Tiny sizes: D = 32, 2 heads, MLP 64, 2 blocks, patch 14, a 3 x 3 pretraining grid
(42 x 42 input). Weights are random float32, saved

  vit_a.pth              authors' naming, torch.save (zip) - config A: offset 0.1, no antialias
  vit_a_hf.safetensors   the same weights in Hugging Face naming (q, k, v split), F32
  rein_a.pth             an mmsegmentation-style checkpoint: {meta, state_dict} with
                         backbone.reins.* (and a decode_head.* key that must be skipped)
  rein_mmengine.pth      the same plus a message_hub entry pickling a foreign object
  lightning_like.ckpt    a PyTorch Lightning-style checkpoint (reader test only)
  vit_b.pth              config B: 4 registers, offset 0, antialias (the hub's _reg models)
  dtypes.pth / dtypes.safetensors   one tensor in F32, F16, BF16, F64, I64 plus a strided view
  hostile_*.pth          a pickle naming os.system, a compressed zip entry, a pickle with an
                         opcode we do not read

and the expected outputs (computed in float64 from the float32 weights; the position embedding is
resampled in float64 too, the C++ double path does the same) in vit_outputs.json. Inputs are not
stored: image b, channel c, pixel (y, x) of an H x W input is
    sin(0.37 * (y * W + x) + 1.3 * c + 0.7 * b) * 1.5
which the C++ test computes the same way.
"""
import io
import json
import math
import os
import struct
import zipfile
from collections import OrderedDict

import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "fixtures", "vit")
D, HEADS, MLP, DEPTH, PATCH, GRID, REG = 32, 2, 64, 2, 14, 3, 4
T_REIN, R_REIN = 5, 2


def make_input(b, h, w):
    y = torch.arange(h, dtype=torch.float64).view(h, 1)
    x = torch.arange(w, dtype=torch.float64).view(1, w)
    out = torch.empty(b, 3, h, w, dtype=torch.float64)
    for bi in range(b):
        for c in range(3):
            out[bi, c] = torch.sin(0.37 * (y * w + x) + 1.3 * c + 0.7 * bi) * 1.5
    return out


def random_vit(seed, registers):
    g = torch.Generator().manual_seed(seed)

    def r(*shape, scale=0.2, offset=0.0):
        return (torch.randn(*shape, generator=g) * scale + offset).float()

    sd = OrderedDict()
    sd["cls_token"] = r(1, 1, D)
    sd["pos_embed"] = r(1, 1 + GRID * GRID, D)
    if registers:
        sd["register_tokens"] = r(1, REG, D)
    sd["mask_token"] = r(1, D)
    sd["patch_embed.proj.weight"] = r(D, 3, PATCH, PATCH, scale=0.03)
    sd["patch_embed.proj.bias"] = r(D)
    for l in range(DEPTH):
        p = f"blocks.{l}."
        sd[p + "norm1.weight"] = r(D, offset=1.0)
        sd[p + "norm1.bias"] = r(D)
        sd[p + "attn.qkv.weight"] = r(3 * D, D)
        sd[p + "attn.qkv.bias"] = r(3 * D)
        sd[p + "attn.proj.weight"] = r(D, D)
        sd[p + "attn.proj.bias"] = r(D)
        sd[p + "ls1.gamma"] = r(D, offset=0.5)
        sd[p + "norm2.weight"] = r(D, offset=1.0)
        sd[p + "norm2.bias"] = r(D)
        sd[p + "mlp.fc1.weight"] = r(MLP, D)
        sd[p + "mlp.fc1.bias"] = r(MLP)
        sd[p + "mlp.fc2.weight"] = r(D, MLP)
        sd[p + "mlp.fc2.bias"] = r(D)
        sd[p + "ls2.gamma"] = r(D, offset=0.5)
    sd["norm.weight"] = r(D, offset=1.0)
    sd["norm.bias"] = r(D)
    return sd


def random_rein(seed):
    g = torch.Generator().manual_seed(seed)

    def r(*shape, scale=0.3):
        return (torch.randn(*shape, generator=g) * scale).float()

    sd = OrderedDict()
    sd["learnable_tokens_a"] = r(DEPTH, T_REIN, R_REIN, scale=1.0)
    sd["learnable_tokens_b"] = r(DEPTH, R_REIN, D, scale=1.0)
    sd["scale"] = torch.tensor(0.7)
    sd["mlp_token2feat.weight"] = r(D, D)
    sd["mlp_token2feat.bias"] = r(D)
    sd["mlp_delta_f.weight"] = r(D, D)
    sd["mlp_delta_f.bias"] = r(D)
    sd["transform.weight"] = r(D, D)
    sd["transform.bias"] = r(D)
    sd["merge.weight"] = r(D, 3 * D)
    sd["merge.bias"] = r(D)
    return sd


def hf_names(sd):
    out = OrderedDict()
    m = {"cls_token": "embeddings.cls_token", "pos_embed": "embeddings.position_embeddings",
         "mask_token": "embeddings.mask_token", "register_tokens": "embeddings.register_tokens",
         "patch_embed.proj.weight": "embeddings.patch_embeddings.projection.weight",
         "patch_embed.proj.bias": "embeddings.patch_embeddings.projection.bias",
         "norm.weight": "layernorm.weight", "norm.bias": "layernorm.bias"}
    for k, v in sd.items():
        if k in m:
            out[m[k]] = v
            continue
        _, l, rest = k.split(".", 2)
        p = f"encoder.layer.{l}."
        if rest.startswith("attn.qkv."):
            kind = rest.split(".")[-1]
            for i, n in enumerate(["query", "key", "value"]):
                out[p + f"attention.attention.{n}.{kind}"] = v[i * D:(i + 1) * D].clone()
            continue
        rest = (rest.replace("attn.proj.", "attention.output.dense.")
                .replace("ls1.gamma", "layer_scale1.lambda1").replace("ls2.gamma", "layer_scale2.lambda1"))
        out[p + rest] = v
    return out


def resample_pos(pos, h, w, offset, antialias):
    n = pos.shape[1] - 1
    m = int(math.sqrt(n))
    if h * w == n and h == w:
        return pos
    cls, grid = pos[:, :1], pos[:, 1:].reshape(1, m, m, -1).permute(0, 3, 1, 2)
    if offset:
        kw = {"scale_factor": ((h + offset) / m, (w + offset) / m)}
    else:
        kw = {"size": (h, w)}
    grid = F.interpolate(grid, mode="bicubic", align_corners=False, antialias=antialias, **kw)
    assert grid.shape[-2:] == (h, w)
    return torch.cat([cls, grid.permute(0, 2, 3, 1).reshape(1, h * w, -1)], dim=1)


def ln(x, w, b):
    return F.layer_norm(x, (x.shape[-1],), w, b, eps=1e-6)


def forward(sd, x, offset, antialias, rein=None):
    """Returns the list of per-block outputs (after Rein when given) and the final-norm output."""
    sd = {k: v.double() for k, v in sd.items()}
    b, _, hh, ww = x.shape
    h, w = hh // PATCH, ww // PATCH
    t = F.conv2d(x, sd["patch_embed.proj.weight"], sd["patch_embed.proj.bias"], stride=PATCH)
    t = t.flatten(2).transpose(1, 2)
    t = torch.cat([sd["cls_token"].expand(b, -1, -1), t], dim=1)
    t = t + resample_pos(sd["pos_embed"], h, w, offset, antialias)
    nreg = 0
    if "register_tokens" in sd:
        nreg = sd["register_tokens"].shape[1]
        t = torch.cat([t[:, :1], sd["register_tokens"].expand(b, -1, -1), t[:, 1:]], dim=1)
    outs = []
    for l in range(DEPTH):
        p = f"blocks.{l}."
        y = ln(t, sd[p + "norm1.weight"], sd[p + "norm1.bias"])
        qkv = F.linear(y, sd[p + "attn.qkv.weight"], sd[p + "attn.qkv.bias"])
        n = qkv.shape[1]
        qkv = qkv.reshape(b, n, 3, HEADS, D // HEADS).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * (D // HEADS) ** -0.5, qkv[1], qkv[2]
        a = (q @ k.transpose(-2, -1)).softmax(dim=-1)
        y = (a @ v).transpose(1, 2).reshape(b, n, D)
        y = F.linear(y, sd[p + "attn.proj.weight"], sd[p + "attn.proj.bias"])
        t = t + sd[p + "ls1.gamma"] * y
        y = ln(t, sd[p + "norm2.weight"], sd[p + "norm2.bias"])
        y = F.linear(F.gelu(F.linear(y, sd[p + "mlp.fc1.weight"], sd[p + "mlp.fc1.bias"])),
                     sd[p + "mlp.fc2.weight"], sd[p + "mlp.fc2.bias"])
        t = t + sd[p + "ls2.gamma"] * y
        if rein is not None:
            rd = {k: v.double() for k, v in rein.items()}
            cls, f = t[:, :1], t[:, 1:]
            tokens = rd["learnable_tokens_a"][l] @ rd["learnable_tokens_b"][l]
            attn = torch.einsum("bnc,mc->bnm", f, tokens) * D ** -0.5
            attn = attn.softmax(dim=-1)
            delta = torch.einsum("bnm,mc->bnc", attn[:, :, 1:],
                                 F.linear(tokens[1:], rd["mlp_token2feat.weight"], rd["mlp_token2feat.bias"]))
            delta = F.linear(delta + f, rd["mlp_delta_f.weight"], rd["mlp_delta_f.bias"])
            t = torch.cat([cls, f + delta * rd["scale"]], dim=1)
        outs.append(t)
    normed = ln(t, sd["norm.weight"], sd["norm.bias"])

    def grid(tok):
        return tok[:, 1 + nreg:].transpose(1, 2).reshape(b, D, h, w)

    return [grid(o) for o in outs], grid(normed)


def write_safetensors(path, tensors, dtypes=None):
    header, blobs, off = {}, [], 0
    for k, v in tensors.items():
        dt = (dtypes or {}).get(k, "F32")
        if dt == "F32":
            raw = v.float().contiguous().numpy().tobytes()
        elif dt == "F16":
            raw = v.half().contiguous().numpy().tobytes()
        elif dt == "BF16":
            raw = v.bfloat16().contiguous().view(torch.int16).numpy().tobytes()
        elif dt == "F64":
            raw = v.double().contiguous().numpy().tobytes()
        elif dt == "I64":
            raw = v.long().contiguous().numpy().tobytes()
        header[k] = {"dtype": dt, "shape": list(v.shape), "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    header["__metadata__"] = {"format": "pt"}
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def flat(t):
    return [float(v) for v in t.detach().reshape(-1).tolist()]


def stored(z, name, data, compress=zipfile.ZIP_STORED):
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))  # reproducible bytes
    info.compress_type = compress
    z.writestr(info, data)


def hostile():
    # 1. A pickle that calls os.system (never run by our reader; it must name the global).
    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    pkl = io.BytesIO()
    import pickle
    pickle.dump({"w": Evil()}, pkl, protocol=2)
    with zipfile.ZipFile(os.path.join(OUT, "hostile_global.pth"), "w", zipfile.ZIP_STORED) as z:
        stored(z, "archive/data.pkl", pkl.getvalue())
    # 2. A torch.save file re-zipped with deflate.
    buf = io.BytesIO()
    torch.save({"w": torch.ones(4)}, buf)
    buf.seek(0)
    with zipfile.ZipFile(buf) as zin, zipfile.ZipFile(os.path.join(OUT, "hostile_deflate.pth"), "w",
                                                      zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            stored(zout, info.filename, zin.read(info.filename), zipfile.ZIP_DEFLATED)
    # 3. An opcode we do not read (protocol 0 INT 'I').
    with zipfile.ZipFile(os.path.join(OUT, "hostile_opcode.pth"), "w", zipfile.ZIP_STORED) as z:
        stored(z, "archive/data.pkl", b"\x80\x02}q\x00X\x01\x00\x00\x00aI42\ns.")


class HyperParams:
    """Stands for the arbitrary objects a Lightning checkpoint's hyper_parameters may pickle."""

    def __init__(self):
        self.lr = 1e-6


def lightning_like():
    """A PyTorch Lightning-style checkpoint: state_dict under official FlowCLAS module names (tiny
    C = 8, one flow step) plus the side entries Lightning writes (loops, callbacks, optimizer
    states with integer keys, hyper-parameters holding a foreign object)."""
    c = 8
    g = torch.Generator().manual_seed(5)
    sd = OrderedDict()
    sd["model.norms.0.weight"] = torch.randn(c, generator=g)
    sd["model.norms.0.bias"] = torch.randn(c, generator=g)
    sd["model.flow_blocks.0.module_list.0.scale"] = torch.randn(1, c, 1, 1, generator=g)
    sd["model.flow_blocks.0.module_list.1.perm"] = torch.randperm(c, generator=g)
    sd["model.base_dists.0.mu"] = torch.randn(c, generator=g)
    sd["model.base_dists.0.log_normalizer"] = torch.tensor(-0.5 * c * math.log(2 * math.pi))
    ckpt = {"epoch": 599, "global_step": 12000, "pytorch-lightning_version": "2.1.3",
            "state_dict": sd, "loops": {"fit_loop": {"state_dict": {}, "epoch_progress": {"total": {"ready": 600}}}},
            "callbacks": {"ModelCheckpoint{'monitor': 'val/AUPRC'}": {"best_model_score": torch.tensor(0.9),
                                                                      "dirpath": "/ckpt"}},
            "optimizer_states": [{"state": {0: {"step": torch.tensor(3.0), "exp_avg": torch.zeros(c)}},
                                  "param_groups": [{"lr": 1e-6, "betas": (0.9, 0.999), "params": [0]}]}],
            "lr_schedulers": [{"last_epoch": 599}], "hparams_name": "kwargs",
            "hyper_parameters": {"net": HyperParams(), "compile": False}}
    torch.save(ckpt, os.path.join(OUT, "lightning_like.ckpt"))


def main():
    os.makedirs(OUT, exist_ok=True)
    lightning_like()
    vit_a, vit_b, rein = random_vit(1, False), random_vit(2, True), random_rein(3)
    torch.save(vit_a, os.path.join(OUT, "vit_a.pth"))
    torch.save(vit_b, os.path.join(OUT, "vit_b.pth"))
    write_safetensors(os.path.join(OUT, "vit_a_hf.safetensors"), hf_names(vit_a))
    mm = OrderedDict((f"backbone.reins.{k}", v) for k, v in rein.items())
    mm["decode_head.conv_seg.weight"] = torch.zeros(3, D)
    torch.save({"meta": {"mmseg_version": "1.2.2", "epoch": 40, "lr": 1e-4, "ok": True,
                         "none": None, "pair": (1, 2), "classes": ["road", "car"]},
                "state_dict": mm}, os.path.join(OUT, "rein_a.pth"))
    # mmengine also pickles objects of its own beside the state dict (message_hub).
    torch.save({"meta": {"epoch": 40}, "state_dict": mm, "message_hub": {"buffer": HyperParams()}},
               os.path.join(OUT, "rein_mmengine.pth"))

    base = torch.arange(-16, 17, dtype=torch.float32).reshape(3, 11) / 8
    big = torch.arange(48, dtype=torch.float32).reshape(6, 8)
    torch.save(OrderedDict([("f32", base), ("f16", base.half()), ("bf16", base.bfloat16()),
                            ("f64", base.double()), ("i64", torch.arange(5)),
                            ("view", big[1:5:2, 1::3]), ("scalar", torch.tensor(2.5))]),
               os.path.join(OUT, "dtypes.pth"))
    write_safetensors(os.path.join(OUT, "dtypes.safetensors"),
                      OrderedDict([("f32", base), ("f16", base), ("bf16", base), ("f64", base),
                                   ("i64", torch.arange(5))]),
                      {"f16": "F16", "bf16": "BF16", "f64": "F64", "i64": "I64"})
    hostile()

    cases = []
    sizes = [(42, 42), (28, 42), (56, 28)]
    for name, sd, offset, aa, rd in [("a", vit_a, 0.1, False, None), ("a_rein", vit_a, 0.1, False, rein),
                                     ("b", vit_b, 0.0, True, None)]:
        for (hh, ww) in sizes:
            bsz = 2 if (hh, ww) == (28, 42) else 1
            x = make_input(bsz, hh, ww)
            blocks, normed = forward(sd, x, offset, aa, rd)
            cases.append({"model": name, "batch": bsz, "height": hh, "width": ww,
                          "shape": list(normed.shape), "block0": flat(blocks[0]),
                          "last_block": flat(blocks[-1]), "last_block_norm": flat(normed)})
    with open(os.path.join(OUT, "vit_outputs.json"), "w") as f:
        json.dump({"embed_dim": D, "heads": HEADS, "mlp_hidden": MLP, "depth": DEPTH,
                   "registers": REG, "rein_tokens": T_REIN, "rein_rank": R_REIN,
                   "dtypes_expected": flat(base), "view_expected": flat(big[1:5:2, 1::3]),
                   "cases": cases}, f)


if __name__ == "__main__":
    main()
