#!/usr/bin/env python3
"""Golden fixture for layers/all_in_one.h: FrEIA's AllInOneBlock as anomalib's FastFlow builds it.

Writes tests/reference/fixtures/all_in_one.json. Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_all_in_one_fixtures.py

FrEIA is not installed here, so the block is written out below in PyTorch, line by line after
FrEIA's own code, for the arguments FastFlow passes (anomalib create_fast_flow_block:
subnet_constructor=subnet_conv_func(kernel_size, hidden_ratio), affine_clamping=clamp,
permute_soft=False) and FrEIA's defaults for the rest. Sources, with the lines each step follows:

  FREIA = vislearn/FrEIA FrEIA/modules/all_in_one_block.py
          @ 08cc21082381a42c1e84a5af510a9100ecdea00e
  FASTFLOW = openvinotoolkit/anomalib src/anomalib/models/image/fastflow/torch_model.py
             @ 241df0e2aea82373bb69c216e73a7e43106aee22
  (anomalib's own copy, src/anomalib/models/components/flow/all_in_one_block.py, computes the same.)

Everything runs in float64 with random weights (global_scale and global_offset moved off their
initial values too). Each case holds the parameters under the C++ layer's names, the permutation,
the input, the outputs, the per-pixel log-det map (and FrEIA's per-image log-det, which the script
checks is its sum), the rev pass at a second input, a cotangent and the gradients of
<g_y, y> + <g_logdet, logdet map> with respect to the input and every parameter.
"""
import json
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
# float64 from construction on: FrEIA's float32 torch.ones(...) * global_scale would round the
# initial scale off 1 by ~1e-7 (FREIA line 140).
torch.set_default_dtype(torch.float64)


def subnet_conv(in_channels, out_channels, kernel_size, hidden_ratio):
    """FASTFLOW lines 41-53 (subnet_conv_func's subnet_conv)."""
    hidden_channels = int(in_channels * hidden_ratio)  # FASTFLOW line 42
    # FASTFLOW line 46: for odd k the ZeroPad2d is k // 2 on every side, i.e. 'same'.
    padding = 2 * (kernel_size // 2 - ((1 + kernel_size) % 2), kernel_size // 2)
    return nn.Sequential(  # FASTFLOW lines 47-53
        nn.ZeroPad2d(padding),
        nn.Conv2d(in_channels, hidden_channels, kernel_size),
        nn.ReLU(),
        nn.ZeroPad2d(padding),
        nn.Conv2d(hidden_channels, out_channels, kernel_size),
    )


class AllInOneBlock(nn.Module):
    """FREIA's AllInOneBlock, 2-D input, for: dims_c = [], gin_block=False, global_affine_type
    'SOFTPLUS', permute_soft=False, learned_householder_permutation=0, reverse_permutation=False
    (FREIA lines 45-53 defaults; FASTFLOW lines 84-89 set subnet_constructor, affine_clamping and
    permute_soft=False)."""

    def __init__(self, channels, subnet_constructor, affine_clamping=2.0, global_affine_init=1.0):
        super().__init__()
        self.sum_dims = (1, 2, 3)  # FREIA line 89, input_rank 2
        split_len1 = channels - channels // 2  # FREIA line 100
        split_len2 = channels // 2  # FREIA line 101
        self.splits = [split_len1, split_len2]  # FREIA line 102
        self.permute_function = F.conv2d  # FREIA lines 105-108, input_rank 2
        self.in_channels = channels  # FREIA line 112
        self.clamp = affine_clamping  # FREIA line 113
        # FREIA line 131: the SOFTPLUS initial global scale (pre-activation).
        global_scale = 2. * np.log(np.exp(0.5 * 10. * global_affine_init) - 1)
        self.softplus = nn.Softplus(beta=0.5)  # FREIA line 132: beta 0.5
        # FREIA lines 140-141.
        self.global_scale = nn.Parameter(torch.ones(1, channels, 1, 1) * float(global_scale))
        self.global_offset = nn.Parameter(torch.zeros(1, channels, 1, 1))
        # FREIA lines 146-148: a hard permutation matrix, w[i, perm[i]] = 1.
        self.perm = np.random.permutation(channels)
        w = np.zeros((channels, channels))
        for i, j in enumerate(self.perm):
            w[i, j] = 1.
        # FREIA lines 159-162 (frozen parameters there; buffers here, not trained either).
        self.register_buffer("w_perm", torch.tensor(w).view(channels, channels, 1, 1))
        self.register_buffer("w_perm_inv", torch.tensor(w.T).view(channels, channels, 1, 1))
        # FREIA line 167 (no condition channels).
        self.subnet = subnet_constructor(self.splits[0], 2 * self.splits[1])

    def global_scale_activation(self, a):
        return 0.1 * self.softplus(a)  # FREIA lines 173-174: 0.1 softplus_{beta=0.5}

    def _permute(self, x, rev=False):
        """FREIA lines 190-205 (GIN off)."""
        scale = self.global_scale_activation(self.global_scale)  # FREIA line 197
        perm_log_jac = torch.sum(torch.log(scale))  # FREIA line 198
        if rev:
            return ((self.permute_function(x, self.w_perm_inv) - self.global_offset) / scale,
                    perm_log_jac)  # FREIA lines 201-202
        return (self.permute_function(x * scale + self.global_offset, self.w_perm),
                perm_log_jac)  # FREIA lines 204-205

    def _affine(self, x, a, rev=False):
        """FREIA lines 215-234 (GIN off); also returns sub_jac for the per-pixel map."""
        a = a * 0.1  # FREIA line 222: the whole coefficient tensor scaled by 0.1
        ch = x.shape[1]  # FREIA line 223
        sub_jac = self.clamp * torch.tanh(a[:, :ch])  # FREIA line 225: clamp * tanh
        if not rev:
            return (x * torch.exp(sub_jac) + a[:, ch:],
                    torch.sum(sub_jac, dim=self.sum_dims), sub_jac)  # FREIA lines 230-231
        return ((x - a[:, ch:]) * torch.exp(-sub_jac),
                -torch.sum(sub_jac, dim=self.sum_dims), sub_jac)  # FREIA lines 233-234

    def forward(self, x, rev=False):
        """FREIA lines 236-277, x a tensor rather than a 1-tuple. Returns (y, FrEIA's per-image
        log-det, the per-pixel log-det map B x 1 x H x W)."""
        if rev:
            x, global_scaling_jac = self._permute(x, rev=True)  # FREIA line 244
        x1, x2 = torch.split(x, self.splits, dim=1)  # FREIA line 249
        x1c = x1  # FREIA line 254
        a1 = self.subnet(x1c)  # FREIA lines 257 / 260
        x2, j2, sub_jac = self._affine(x2, a1, rev=rev)  # FREIA lines 258 / 261
        log_jac_det = j2  # FREIA line 263
        x_out = torch.cat((x1, x2), 1)  # FREIA line 264
        if not rev:
            x_out, global_scaling_jac = self._permute(x_out, rev=False)  # FREIA line 267
        n_pixels = x_out[0, :1].numel()  # FREIA line 274
        log_jac_det = log_jac_det + (-1)**rev * n_pixels * global_scaling_jac  # FREIA line 275
        # The same log-det per pixel: sum_c sub_jac + sum_c log scale, negated for rev.
        sign = -1.0 if rev else 1.0
        log_jac_map = sign * (torch.sum(sub_jac, dim=1, keepdim=True) + global_scaling_jac)
        return x_out, log_jac_det, log_jac_map


def flat(t):
    return t.detach().reshape(-1).tolist()


def case(name, seed, channels, kernel, hidden_ratio, clamp, shape):
    torch.manual_seed(seed)
    np.random.seed(seed)
    block = AllInOneBlock(
        channels, lambda i, o: subnet_conv(i, o, kernel, hidden_ratio), affine_clamping=clamp)
    scale0 = block.global_scale_activation(block.global_scale)
    assert torch.allclose(scale0, torch.ones_like(scale0), atol=1e-12), "init scale is not 1"
    with torch.no_grad():
        # Off the initial values: global scale near its init (a scale near 1), offset around 0;
        # the last conv enlarged so that 0.1 a reaches tanh's curved part.
        block.global_scale.add_(torch.randn_like(block.global_scale) * 0.5)
        block.global_offset.copy_(torch.randn_like(block.global_offset) * 0.3)
        block.subnet[4].weight.mul_(20.0)
        block.subnet[4].bias.copy_(torch.randn_like(block.subnet[4].bias) * 5.0)
    b, h, w = shape
    x = torch.randn(b, channels, h, w, dtype=torch.float64, requires_grad=True)
    y, ld_image, ld_map = block(x)
    assert torch.allclose(ld_map.sum(dim=(1, 2, 3)), ld_image, rtol=0, atol=1e-12)
    x_back, _, ld_back = block(y, rev=True)
    assert torch.allclose(x_back, x, atol=1e-12) and torch.allclose(ld_back, -ld_map, atol=1e-12)
    z = torch.randn(b, channels, h, w, dtype=torch.float64)
    with torch.no_grad():
        x_rev, ld_rev_image, ld_rev_map = block(z, rev=True)
    assert torch.allclose(ld_rev_map.sum(dim=(1, 2, 3)), ld_rev_image, rtol=0, atol=1e-12)
    g_y, g_ld = torch.randn_like(y), torch.randn_like(ld_map)
    ((y * g_y).sum() + (ld_map * g_ld).sum()).backward()
    names = {"global_scale": "global_scale", "global_offset": "global_offset",
             "subnet.1.weight": "subnet.c1.weight", "subnet.1.bias": "subnet.c1.bias",
             "subnet.4.weight": "subnet.c2.weight", "subnet.4.bias": "subnet.c2.bias"}
    params, grads = {}, {}
    for n, p in block.named_parameters():
        params[names[n]] = {"shape": list(p.shape), "values": flat(p)}
        grads[names[n]] = flat(p.grad)
    s = block.clamp * torch.tanh(0.1 * block.subnet(x[:, :block.splits[0]])[:, :block.splits[1]])
    print(f"{name}: |s| up to {s.abs().max().item():.3f}, scale in "
          f"[{block.global_scale_activation(block.global_scale).min().item():.3f}, "
          f"{block.global_scale_activation(block.global_scale).max().item():.3f}]")
    return {"name": name, "channels": channels, "kernel": kernel, "hidden_ratio": hidden_ratio,
            "clamp": clamp, "shape": [b, channels, h, w], "perm": block.perm.tolist(),
            "params": params, "x": flat(x), "y": flat(y), "logdet": flat(ld_map),
            "logdet_per_image": flat(ld_image), "inverse_y": flat(z), "inverse_x": flat(x_rev),
            "inverse_logdet": flat(ld_rev_map), "g_y": flat(g_y), "g_logdet": flat(g_ld),
            "grad_x": flat(x.grad), "grad_params": grads}


def main():
    fixture = {"torch": torch.__version__, "cases": [
        case("kernel3", 11, channels=5, kernel=3, hidden_ratio=1.0, clamp=2.0, shape=(2, 3, 4)),
        case("kernel1", 12, channels=6, kernel=1, hidden_ratio=1.7, clamp=1.5, shape=(2, 4, 3)),
    ]}
    path = os.path.join(HERE, "fixtures", "all_in_one.json")
    with open(path, "w") as f:
        json.dump(fixture, f)
    print("wrote", path)


if __name__ == "__main__":
    main()
