#!/usr/bin/env python3
"""Golden fixtures for loading the released FlowCLAS checkpoints (model_io/official_checkpoint.h).

Writes tests/reference/fixtures/official/ (about 230 KB). Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_official_checkpoint_fixtures.py

FrEIA is not installed here, so the official module structure is rebuilt below in plain PyTorch
with exactly the parameter and buffer names, shapes and computations of the official code
(TRAILab/FlowCLAS at e451e6c: core/models/flowclas/flowclas_model.py, core/models/components/
flow/{subnet,distributions,invertible_modules}.py) and of the FrEIA modules it builds on
(SequenceINN.module_list, ActNorm's loc / log_scale / is_initialized, PermuteRandom's perm /
perm_inv kept as non-trainable parameters, AffineCouplingOneSided with clamp 2 and TANH).
The weights are random float32 — non-trivial Actnorm, random permutations, a coupling whose last
conv is not zero — and the file is written as Lightning writes it: torch.save of
{"epoch", "global_step", "pytorch-lightning_version", "state_dict", "loops", "callbacks",
"optimizer_states", "lr_schedulers", "hyper_parameters"}, the state dict holding the Lightning
module's own buffers (prev_loss, the thresholds' value) beside model.*.

  flowclas_tiny.ckpt      C = 34 (the builtin encoder's channels, so flowclas_eval can run it),
                          L = 2 residual-subnet blocks, projection 8, segmentation head K = 5
  flowclas_tiny.json      features (B = 2, 34 x 5 x 7), and from the PyTorch model (float64 from
                          the float32 weights): the eval-mode log_p the official score uses, the
                          anomaly score at 10 x 14 (bilinear, align_corners False) and the true
                          log-density per cell (training-mode log_p)
  small_*.ckpt            C = 4, L = 1, no segmentation head (as the ALLO model), for the
                          loader's errors: small_ok, small_missing, small_unexpected,
                          small_shapes, small_bad_perm, small_fractional_perm, small_uninitialised,
                          small_simple_subnet, small_huge_index, small_odd (C = 5)
  small_{bf16,f16}.ckpt   small_ok's model kept in bf16 / fp16 (module.to(dtype): every floating
                          tensor rounded, log_normalizer included), as a half-precision model saves
  small_{bf16,f16}_as_f32.ckpt   the same rounded weights in float32, log_normalizer the float32
                          model's: loaded, the pair scores bit for bit the same
  small_bf16_cast_back.ckpt   the bf16 model cast back with .float(): its log_normalizer keeps the
                          bf16 rounding (-3.671875 for -3.6757541), which holds no more bits than
                          a bf16: loaded, checked at bf16 precision
  small_bf16_bad_normalizer.ckpt   bf16, log_normalizer that of C = 6
  small_f32_off_normalizer.ckpt   float32, log_normalizer 1e-5 relative off: refused at float32
                          precision
  small_legacy.ckpt       small_ok in PyTorch's legacy serialization
                          (_use_new_zipfile_serialization=False), which the loader refuses naming it
"""
import copy
import io
import json
import math
import os
import pickle
import pickletools
import struct
import types
from collections import OrderedDict

import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "fixtures", "official")


class ActNorm(nn.Module):
    """FrEIA ActNorm as FlowCLAS uses it: y = (x - loc) / exp(log_scale), per channel."""

    def __init__(self, c):
        super().__init__()
        self.register_buffer("is_initialized", torch.tensor(False))
        self.log_scale = nn.Parameter(torch.empty(1, c, 1, 1))
        self.loc = nn.Parameter(torch.empty(1, c, 1, 1))

    def forward(self, x):
        return (x - self.loc) / torch.exp(self.log_scale)


class PermuteRandom(nn.Module):
    """FrEIA PermuteRandom: y = x[:, perm]; perm and perm_inv are non-trainable parameters."""

    def __init__(self, c, g):
        super().__init__()
        perm = torch.randperm(c, generator=g)
        inv = torch.empty_like(perm)
        inv[perm] = torch.arange(c)
        self.perm = nn.Parameter(perm, requires_grad=False)
        self.perm_inv = nn.Parameter(inv, requires_grad=False)

    def forward(self, x):
        return x[:, self.perm]


class ResidualSubnet(nn.Module):
    """The official residual subnet (hidden ratio 1: no downsample branch)."""

    def __init__(self, cin, cout):
        super().__init__()
        self.gn1 = nn.GroupNorm(1, cin)
        self.conv1 = nn.Conv2d(cin, cin, 3, padding=1, bias=False)
        self.gn2 = nn.GroupNorm(1, cin)
        self.conv2 = nn.Conv2d(cin, cin, 1, bias=False)
        self.gn3 = nn.GroupNorm(1, cin)
        self.conv3 = nn.Conv2d(cin, cin, 3, padding=1, bias=False)
        self.conv_out = nn.Conv2d(cin, cout, 1, bias=False)

    def forward(self, x):
        out = self.conv1(F.relu(self.gn1(x)))
        out = self.conv2(F.relu(self.gn2(out)))
        out = self.conv3(F.relu(self.gn3(out)))
        return self.conv_out(out + x)


class AffineCouplingOneSided(nn.Module):
    """FrEIA AffineCouplingOneSided, clamp 2, clamp_activation TANH."""

    def __init__(self, c, clamp=2.0):
        super().__init__()
        self.split_len1 = round(c * 0.5)
        self.split_len2 = c - self.split_len1
        self.clamp = clamp
        self.subnet = ResidualSubnet(self.split_len1, 2 * self.split_len2)

    def forward(self, x):
        x1, x2 = torch.split(x, [self.split_len1, self.split_len2], dim=1)
        a = self.subnet(x1)
        s = self.clamp * torch.tanh(a[:, :self.split_len2])
        t = a[:, self.split_len2:]
        return torch.cat((x1, x2 * torch.exp(s) + t), 1)


class SequenceINN(nn.Module):
    def __init__(self, c, blocks, g):
        super().__init__()
        self.module_list = nn.ModuleList()
        for _ in range(blocks):
            self.module_list.append(ActNorm(c))
            self.module_list.append(PermuteRandom(c, g))
            self.module_list.append(AffineCouplingOneSided(c))

    def forward(self, x):
        for m in self.module_list:
            x = m(x)
        return x


class MultivariateNormal(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.dim = c
        self.mu = nn.Parameter(torch.zeros(c))
        self.log_scale = nn.Parameter(torch.zeros(c))
        self.register_buffer("log_normalizer", -0.5 * c * torch.log(torch.tensor(2 * torch.pi)))

    def log_prob(self, z, true_logp):
        u = (z - self.mu.view(1, -1, 1, 1)) * torch.exp(-self.log_scale.view(1, -1, 1, 1))
        if true_logp:  # the training-mode branch: the full log-density
            return self.log_normalizer - self.log_scale.sum() - 0.5 * (u ** 2).sum(1, keepdim=True)
        # the eval-mode branch the anomaly score reads
        return torch.mean(-0.5 * u ** 2 - self.log_scale.view(1, -1, 1, 1), dim=1, keepdim=True)


class FlowCLASModel(nn.Module):
    def __init__(self, c, blocks, proj_dim, num_classes, g):
        super().__init__()
        self.norms = nn.ModuleList([nn.LayerNorm((c,))])
        self.flow_blocks = nn.ModuleList([SequenceINN(c, blocks, g)])
        self.base_dists = nn.ModuleList([MultivariateNormal(c)])
        self.proj_heads = nn.ModuleList([nn.Conv2d(c, proj_dim, 1)])
        self.seg_heads = None
        if num_classes:
            self.seg_heads = nn.ModuleList([nn.Sequential(
                nn.Conv2d(c, c // 2, 3, padding=1), nn.BatchNorm2d(c // 2), nn.ReLU(inplace=True),
                nn.Conv2d(c // 2, num_classes, 1))])

    def log_p(self, features, true_logp):
        h = self.norms[0](features.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)
        return self.base_dists[0].log_prob(self.flow_blocks[0](h), true_logp)


class Threshold(nn.Module):
    def __init__(self):
        super().__init__()
        self.register_buffer("value", torch.tensor(0.5))


class LightningFlowCLAS(nn.Module):
    """The Lightning module's state: model.* plus its own buffers."""

    def __init__(self, model):
        super().__init__()
        self.model = model
        self.register_buffer("prev_loss", torch.tensor(0.0))
        self.image_threshold = Threshold()
        self.pixel_threshold = Threshold()


def randomise(module, g):
    with torch.no_grad():
        for name, p in module.named_parameters():
            if name.endswith(".perm") or name.endswith(".perm_inv"):
                continue
            offset = 1.0 if name.endswith("weight") and p.dim() == 1 else 0.0
            scale = 0.03 if "subnet.conv" in name else 0.3
            p.copy_(torch.randn(p.shape, generator=g) * scale + offset)
        for name, b in module.named_buffers():
            if name.endswith("is_initialized"):
                b.fill_(True)
            elif name.endswith("running_mean"):
                b.copy_(torch.randn(b.shape, generator=g) * 0.1)
            elif name.endswith("running_var"):
                b.copy_(torch.rand(b.shape, generator=g) + 0.5)
            elif name.endswith("num_batches_tracked"):
                b.fill_(1234)
        # Keep z near the base's scale so the scores spread over (0, 1): ActNorm's loc ~ N(0, 0.3),
        # log_scale ~ N(0.3, 0.2); the base's log_scale ~ N(0.2, 0.2).
        for name, p in module.named_parameters():
            if name.endswith(".loc"):
                p.copy_(torch.randn(p.shape, generator=g) * 0.3)
            elif name.endswith(".log_scale"):
                offset = 0.3 if "module_list" in name else 0.2
                p.copy_(torch.randn(p.shape, generator=g) * 0.2 + offset)


def lightning_file(module, hyper):
    sd = module.state_dict()
    return {
        "epoch": 599, "global_step": 1125000, "pytorch-lightning_version": "2.5.5",
        "state_dict": sd,
        "loops": {"fit_loop": {"state_dict": {}, "epoch_progress": {"total": {"ready": 600}}}},
        "callbacks": {"ModelCheckpoint{'monitor': 'p_FPR95-Fishy', 'mode': 'min'}":
                      {"best_model_score": torch.tensor(0.007), "dirpath": "/ckpt"}},
        "optimizer_states": [{"state": {0: {"step": torch.tensor(3.0),
                                            "exp_avg": torch.zeros(4)}},
                              "param_groups": [{"lr": 1e-6, "weight_decay": 1e-5}]}],
        "lr_schedulers": [{"last_epoch": 3}],
        "hyper_parameters": hyper,
    }


def tolist(t):
    return [float(v) for v in t.detach().reshape(-1).tolist()]


def tiny():
    c, blocks, proj, k, b, h, w = 34, 2, 8, 5, 2, 5, 7
    g = torch.Generator().manual_seed(13)
    model = FlowCLASModel(c, blocks, proj, k, g)
    randomise(model, g)
    module = LightningFlowCLAS(model)
    # hyper_parameters pickles a foreign object, as jsonargparse's Namespace does in real files.
    hyper = {"backbone": "rein_dinov2", "flow_steps": blocks, "subnet_type": "residual",
             "proj_dim": proj, "num_classes": k, "use_seg": True,
             "backbone_cfg": types.SimpleNamespace(embed_dim=1024)}
    torch.save(lightning_file(module, hyper), os.path.join(OUT, "flowclas_tiny.ckpt"))

    features = torch.randn(b, c, h, w, generator=g).float()
    ref = model.double().eval()
    with torch.no_grad():
        x = features.double()
        log_p = ref.log_p(x, true_logp=False)
        score = 1.0 - F.interpolate(torch.exp(log_p), size=(2 * h, 2 * w), mode="bilinear",
                                    align_corners=False)
        log_density = ref.log_p(x, true_logp=True)
    out = {"channels": c, "blocks": blocks, "projection_channels": proj, "num_classes": k,
           "features_shape": list(features.shape), "features": tolist(features),
           "score_height": 2 * h, "score_width": 2 * w,
           "eval_log_p": tolist(log_p), "score": tolist(score), "log_density": tolist(log_density),
           "perm_block1": [int(v) for v in model.flow_blocks[0].module_list[4].perm.tolist()]}
    with open(os.path.join(OUT, "flowclas_tiny.json"), "w") as f:
        json.dump(out, f)


def small():
    c = 4
    g = torch.Generator().manual_seed(7)
    model = FlowCLASModel(c, 1, 2, 0, g)
    randomise(model, g)
    module = LightningFlowCLAS(model)
    hyper = {"flow_steps": 1}

    def save(name, edit=None):
        ckpt = lightning_file(module, hyper)
        ckpt["state_dict"] = OrderedDict(ckpt["state_dict"])
        if edit:
            edit(ckpt["state_dict"])
        torch.save(ckpt, os.path.join(OUT, f"small_{name}.ckpt"))

    blk = "model.flow_blocks.0.module_list."

    def missing(sd):
        del sd[blk + "1.perm"]
        del sd["model.base_dists.0.mu"]

    def unexpected(sd):
        sd[blk + "2.subnet.downsample.2.weight"] = torch.zeros(2, 2, 1, 1)
        sd["model.extra_head.weight"] = torch.zeros(3)

    def shapes(sd):
        sd["model.proj_heads.0.weight"] = torch.zeros(2, 5, 1, 1)
        sd[blk + "2.subnet.conv1.weight"] = torch.zeros(2, 2, 1, 1)

    def bad_perm(sd):
        sd[blk + "1.perm"] = torch.tensor([0, 1, 1, 3])

    def fractional_perm(sd):  # indices held as floats, one of them not whole
        sd[blk + "1.perm"] = torch.tensor([0.0, 1.5, 2.0, 3.0])

    def uninitialised(sd):
        sd[blk + "0.is_initialized"] = torch.tensor(False)

    def simple_subnet(sd):  # FrEIA's other subnet: ConvNet2d's net.0 / net.2
        for k in [k for k in sd if ".subnet." in k]:
            del sd[k]
        sd[blk + "2.subnet.net.0.weight"] = torch.zeros(4, 2, 3, 3)
        sd[blk + "2.subnet.net.2.weight"] = torch.zeros(4, 4, 3, 3)

    def huge_index(sd):
        sd[blk + "99999.loc"] = torch.zeros(1)

    save("ok")
    save("simple_subnet", simple_subnet)
    save("huge_index", huge_index)
    save("missing", missing)
    save("unexpected", unexpected)
    save("shapes", shapes)
    save("bad_perm", bad_perm)
    save("fractional_perm", fractional_perm)
    save("uninitialised", uninitialised)
    odd = LightningFlowCLAS(FlowCLASModel(5, 1, 2, 0, g))  # C = 5: FrEIA splits 2 + 3, we 3 + 2
    randomise(odd, g)
    torch.save(lightning_file(odd, hyper), os.path.join(OUT, "small_odd.ckpt"))
    half_precision(module, hyper)
    save_legacy(lightning_file(module, hyper), os.path.join(OUT, "small_legacy.ckpt"))


def save_legacy(obj, path):
    """torch.save in the legacy serialization, made reproducible. That format names each storage
    by its address (str(storage._cdata)), which changes from run to run, and writes the storages
    after the object's pickle in the order of those names. Here the names become "0", "1", ... in
    the order the storages are met in obj, and the storages follow in the order of the new names,
    as torch.save would lay them out had it chosen those names."""
    buf = io.BytesIO()
    torch.save(obj, buf, _use_new_zipfile_serialization=False)
    data = buf.getvalue()

    def storages(o):
        if torch.is_tensor(o):
            yield o.storage()
        elif isinstance(o, dict):
            for v in o.values():
                yield from storages(v)
        elif isinstance(o, (list, tuple)):
            for v in o:
                yield from storages(v)

    named = {}  # old name -> (new name, bytes per element)
    for st in storages(obj):
        named.setdefault(str(st._storage._cdata), (str(len(named)), st.element_size()))
    stream = io.BytesIO(data)
    for _ in range(3):  # the magic number, the protocol version, sys_info
        pickle.load(stream)
    out, copied = bytearray(), 0
    for op, arg, pos in pickletools.genops(stream):  # the object's pickle, not built
        if op.name == "BINUNICODE" and arg in named:
            new = named[arg][0].encode()
            out += data[copied:pos] + b"X" + struct.pack("<I", len(new)) + new
            copied = pos + 5 + len(arg.encode())
    out += data[copied:stream.tell()]
    old_keys = pickle.load(stream)
    assert sorted(old_keys) == sorted(named), "every storage of the file is one of obj's"
    blocks = {}
    for key in old_keys:  # each storage: its element count (int64), then its bytes
        numel = struct.unpack("<q", stream.read(8))[0]
        blocks[named[key][0]] = struct.pack("<q", numel) + stream.read(numel * named[key][1])
    assert stream.read() == b""
    new_keys = sorted(blocks)
    out += pickle.dumps(new_keys, protocol=2) + b"".join(blocks[k] for k in new_keys)
    with open(path, "wb") as f:
        f.write(out)
    again = torch.load(path)["state_dict"]
    assert all(torch.equal(v, again[k]) for k, v in obj["state_dict"].items())


def half_precision(module, hyper):
    normalizer = "model.base_dists.0.log_normalizer"

    def save(name, sd):
        ckpt = lightning_file(module, hyper)
        ckpt["state_dict"] = sd
        torch.save(ckpt, os.path.join(OUT, f"small_{name}.ckpt"))

    for dtype, tag in ((torch.bfloat16, "bf16"), (torch.float16, "f16")):
        half = copy.deepcopy(module).to(dtype)
        save(tag, half.state_dict())
        widened = OrderedDict((k, v.float() if v.is_floating_point() else v)
                              for k, v in half.state_dict().items())
        widened[normalizer] = module.state_dict()[normalizer].clone()
        save(f"{tag}_as_f32", widened)
        if dtype == torch.bfloat16:
            save("bf16_cast_back", copy.deepcopy(half).float().state_dict())
            bad = half.state_dict()
            bad[normalizer] = MultivariateNormal(6).log_normalizer.to(dtype)
            save("bf16_bad_normalizer", bad)
    # float32, off by 1e-5 relative: more than a float32 computation explains, and not a value
    # a half type holds (its low significand bits are not zero).
    off = OrderedDict(module.state_dict())
    off[normalizer] = off[normalizer] * (1 + 1e-5)
    save("f32_off_normalizer", off)


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    tiny()
    small()
