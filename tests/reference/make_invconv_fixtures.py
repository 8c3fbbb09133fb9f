#!/usr/bin/env python3
"""Golden fixture for layers/invconv.h: Glow's LU-decomposed invertible 1x1 convolution.

Writes tests/reference/fixtures/invconv.json. Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_invconv_fixtures.py

The computation is openai/glow's model.py (commit d3906b2f), invertible_1x1_conv (line 438), its
"LU-decomposed version" branch (lines 475-542), transcribed op for op in PyTorch float64:
  lines 502-506  every factor is cast to float64 ........................... here: all float64
  lines 510-511  l_mask = tril(ones, -1);  L = l * l_mask + I
  line  512      U = u * l_mask^T + diag(sign_s * exp(log_s))
  line  513      W = P (L U)
  lines 516-519  W^-1 = U^-1 (L^-1 P^-1)
  lines 529-532  forward: z = conv2d(z, reshape(W, [1, 1, C, C])), NHWC with an HWIO kernel, i.e.
                 z_out[n, h, w, o] = sum_i z[n, h, w, i] W[i, o];  logdet += sum(log_s) * H * W
  lines 537-540  reverse: the same with W^-1;  logdet -= sum(log_s) * H * W
The parameters are random rather than Glow's orthogonal init (lines 485-492), so that W is not
orthogonal and every gradient is exercised; P is a random permutation matrix, sign_s random +-1,
and l and u random in every entry (Glow's masks drop the entries outside the strict triangles).
The init itself is checked in C++ (tests/layers/invconv_test.cc: W0 orthogonal, |det W0| = 1).

The C++ layer takes and returns NCHW maps and a per-pixel log-det map B x 1 x H x W (Glow's
per-image logdet is its sum over the pixels). The fixture holds, under the C++ names:
  params l, u, log_s; perm (P[i, perm[i]] = 1) and sign; x, y, logdet (the forward's map); a
  cotangent (g_y, g_logdet) and the gradients of <g_y, y> + <g_logdet, logdet> w.r.t. x and every
  parameter; the same for the reverse direction at an input v (x_inv, logdet_inv, grad_v, ...).
"""
import json
import os

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
DTYPE = torch.float64


def flat(t):
    return t.detach().reshape(-1).tolist()


def glow_weights(p, l, u, sign_s, log_s):
    """W and W^-1 as model.py lines 510-519 compute them."""
    c = p.shape[0]
    l_mask = torch.tril(torch.ones(c, c, dtype=DTYPE), -1)
    lower = l * l_mask + torch.eye(c, dtype=DTYPE)
    upper = u * l_mask.t() + torch.diag(sign_s * torch.exp(log_s))
    w = p @ (lower @ upper)
    w_inv = torch.linalg.inv(upper) @ (torch.linalg.inv(lower) @ torch.linalg.inv(p))
    return w, w_inv


def glow_conv1x1(z_nchw, w, log_s, reverse):
    """model.py lines 529-532 (reverse: 537-540) on an NCHW map, with the per-pixel log-det."""
    z = z_nchw.permute(0, 2, 3, 1)  # NHWC, as Glow's maps are
    out = torch.einsum("nhwi,io->nhwo", z, w)  # tf.nn.conv2d with the HWIO kernel [1, 1, C, C]
    b, h, wd, _ = z.shape
    per_pixel = (-1.0 if reverse else 1.0) * log_s.sum() * torch.ones(b, 1, h, wd, dtype=DTYPE)
    # Glow's per-image term, sum(log_s) * H * W, is the map's sum over the pixels.
    glow_logdet = (-1.0 if reverse else 1.0) * log_s.sum() * (h * wd)
    assert torch.allclose(per_pixel.sum(dim=(1, 2, 3)), glow_logdet.expand(b))
    return out.permute(0, 3, 1, 2), per_pixel


def direction(x, w_of, log_s, params, reverse):
    """Output, log-det, a cotangent and the gradients of <cotangent, (output, log-det)>."""
    y, logdet = glow_conv1x1(x, w_of(), log_s, reverse)
    g_y, g_ld = torch.randn_like(y), torch.randn_like(logdet)
    grads = torch.autograd.grad((y * g_y).sum() + (logdet * g_ld).sum(), [x] + params)
    return y, logdet, g_y, g_ld, grads


def invconv():
    torch.manual_seed(4)
    c, b, h, w = 5, 2, 3, 4
    perm = torch.randperm(c)
    p = torch.zeros(c, c, dtype=DTYPE)
    p[torch.arange(c), perm] = 1.0
    sign_s = torch.where(torch.rand(c) < 0.5, -1.0, 1.0).to(DTYPE)
    l = (0.4 * torch.randn(c, c, dtype=DTYPE)).requires_grad_()
    u = (0.4 * torch.randn(c, c, dtype=DTYPE)).requires_grad_()
    log_s = (0.3 * torch.randn(c, dtype=DTYPE)).requires_grad_()
    params = [l, u, log_s]
    x = torch.randn(b, c, h, w, dtype=DTYPE, requires_grad=True)
    v = torch.randn(b, c, h, w, dtype=DTYPE, requires_grad=True)

    y, ld, g_y, g_ld, grads = direction(
        x, lambda: glow_weights(p, l, u, sign_s, log_s)[0], log_s, params, reverse=False)
    x_inv, ld_inv, g_x_inv, g_ld_inv, grads_inv = direction(
        v, lambda: glow_weights(p, l, u, sign_s, log_s)[1], log_s, params, reverse=True)
    # The reverse undoes the forward (Glow's W^-1 by the factors' inverses).
    x_back, _ = glow_conv1x1(y, glow_weights(p, l, u, sign_s, log_s)[1], log_s, reverse=True)
    assert torch.allclose(x_back, x, atol=1e-12)

    names = ("l", "u", "log_s")
    return {
        "channels": c, "shape": [b, c, h, w],
        "params": {n: {"shape": list(t.shape), "values": flat(t)} for n, t in zip(names, params)},
        "perm": perm.tolist(), "sign": [int(s) for s in sign_s.tolist()],
        "x": flat(x), "y": flat(y), "logdet": flat(ld), "g_y": flat(g_y), "g_logdet": flat(g_ld),
        "grad_x": flat(grads[0]), "grad_params": {n: flat(g) for n, g in zip(names, grads[1:])},
        "v": flat(v), "x_inv": flat(x_inv), "logdet_inv": flat(ld_inv), "g_x_inv": flat(g_x_inv),
        "g_logdet_inv": flat(g_ld_inv), "grad_v": flat(grads_inv[0]),
        "grad_params_inv": {n: flat(g) for n, g in zip(names, grads_inv[1:])},
        "glow": "openai/glow model.py@d3906b2f invertible_1x1_conv (LU)",
        "torch": torch.__version__,
    }


def main():
    path = os.path.join(HERE, "fixtures", "invconv.json")
    with open(path, "w") as f:
        json.dump(invconv(), f)
    print("wrote", path)


if __name__ == "__main__":
    main()
