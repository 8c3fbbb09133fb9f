#!/usr/bin/env python3
"""Golden fixtures for the rational-quadratic spline (graph/ops/rq_spline.h) and the spline
coupling (layers/spline_coupling.h), from nflows' algorithm re-implemented in PyTorch.

Writes tests/reference/fixtures/spline.json. Run with Debian's python3-torch:
    /usr/bin/python3 tests/reference/make_spline_fixtures.py

The functions below follow nflows (github.com/bayesiains/nflows) line by line:
  RQ   = nflows/transforms/splines/rational_quadratic.py at 06b24359fa158d47c95a56e4348ec7029e344079
  CPL  = nflows/transforms/coupling.py                   at 0ac922589da4ed15144f5e2adfce0b3551e69bfd
  TU   = nflows/utils/torchutils.py                      at 0ac922589da4ed15144f5e2adfce0b3551e69bfd
with the file and lines cited at each step. Everything runs in float64. The fixture holds
  "op":    the bare spline (temperature 1) on B x C x H x W inputs inside and outside the tails,
           at +-B and 1e-9 on either side of inner knots, forward and inverse: the raw parameters
           in the C++ layout (B x C (3K-1) x H x W, which CPL reshapes to B x C x H x W x 3K-1), the
           outputs, the log-det per element and per pixel, cotangents and the gradients of
           <g_y, y> + <g_logdet, logdet per pixel> w.r.t. the inputs and the raw parameters;
  "layer": one spline coupling with the residual subnet (layers/subnets.h) of random weights
           under the C++ parameter names: x -> y, logdet per pixel, the inverse of y, and the
           gradients of the forward at x and of the inverse at a second input.
"""
import json
import math
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))

DEFAULT_MIN_BIN_WIDTH = 1e-3  # RQ line 8
DEFAULT_MIN_BIN_HEIGHT = 1e-3  # RQ line 9
DEFAULT_MIN_DERIVATIVE = 1e-3  # RQ line 10


def searchsorted(bin_locations, inputs, eps=1e-6):
    """TU lines 135-137: the last knot moved up by eps, so that x = B lands in the last bin."""
    bin_locations[..., -1] += eps
    return torch.sum(inputs[..., None] >= bin_locations, dim=-1) - 1


def rational_quadratic_spline(inputs, unnormalized_widths, unnormalized_heights,
                              unnormalized_derivatives, inverse, left, right, bottom, top,
                              min_bin_width, min_bin_height, min_derivative):
    """RQ lines 64-174 (inputs inside [left, right], one spline per element)."""
    num_bins = unnormalized_widths.shape[-1]  # RQ line 81
    assert min_bin_width * num_bins <= 1.0 and min_bin_height * num_bins <= 1.0  # RQ lines 83-86

    widths = F.softmax(unnormalized_widths, dim=-1)  # RQ lines 88-95
    widths = min_bin_width + (1 - min_bin_width * num_bins) * widths
    cumwidths = torch.cumsum(widths, dim=-1)
    cumwidths = F.pad(cumwidths, pad=(1, 0), mode="constant", value=0.0)
    cumwidths = (right - left) * cumwidths + left
    cumwidths[..., 0] = left
    cumwidths[..., -1] = right
    widths = cumwidths[..., 1:] - cumwidths[..., :-1]

    derivatives = min_derivative + F.softplus(unnormalized_derivatives)  # RQ line 97

    heights = F.softmax(unnormalized_heights, dim=-1)  # RQ lines 99-106
    heights = min_bin_height + (1 - min_bin_height * num_bins) * heights
    cumheights = torch.cumsum(heights, dim=-1)
    cumheights = F.pad(cumheights, pad=(1, 0), mode="constant", value=0.0)
    cumheights = (top - bottom) * cumheights + bottom
    cumheights[..., 0] = bottom
    cumheights[..., -1] = top
    heights = cumheights[..., 1:] - cumheights[..., :-1]

    # RQ lines 108-111 (searchsorted moves the last knot of its argument in place; only the
    # knots 0..K-1 are gathered below, as in nflows).
    if inverse:
        bin_idx = searchsorted(cumheights, inputs)[..., None]
    else:
        bin_idx = searchsorted(cumwidths, inputs)[..., None]

    input_cumwidths = cumwidths.gather(-1, bin_idx)[..., 0]  # RQ lines 113-123
    input_bin_widths = widths.gather(-1, bin_idx)[..., 0]
    input_cumheights = cumheights.gather(-1, bin_idx)[..., 0]
    delta = heights / widths
    input_delta = delta.gather(-1, bin_idx)[..., 0]
    input_derivatives = derivatives.gather(-1, bin_idx)[..., 0]
    input_derivatives_plus_one = derivatives[..., 1:].gather(-1, bin_idx)[..., 0]
    input_heights = heights.gather(-1, bin_idx)[..., 0]

    slope_sum = input_derivatives + input_derivatives_plus_one - 2 * input_delta
    if inverse:  # RQ lines 125-153: the root of the bin's quadratic in the stable form
        a = (inputs - input_cumheights) * slope_sum + input_heights * (input_delta -
                                                                       input_derivatives)
        b = input_heights * input_derivatives - (inputs - input_cumheights) * slope_sum
        c = -input_delta * (inputs - input_cumheights)
        discriminant = b.pow(2) - 4 * a * c
        assert (discriminant >= 0).all()  # RQ line 135
        root = (2 * c) / (-b - torch.sqrt(discriminant))  # RQ line 137
        outputs = root * input_bin_widths + input_cumwidths
        theta_one_minus_theta = root * (1 - root)
        denominator = input_delta + slope_sum * theta_one_minus_theta
        derivative_numerator = input_delta.pow(2) * (
            input_derivatives_plus_one * root.pow(2) + 2 * input_delta * theta_one_minus_theta +
            input_derivatives * (1 - root).pow(2))
        logabsdet = torch.log(derivative_numerator) - 2 * torch.log(denominator)
        return outputs, -logabsdet
    theta = (inputs - input_cumwidths) / input_bin_widths  # RQ lines 155-174
    theta_one_minus_theta = theta * (1 - theta)
    numerator = input_heights * (input_delta * theta.pow(2) +
                                 input_derivatives * theta_one_minus_theta)
    denominator = input_delta + slope_sum * theta_one_minus_theta
    outputs = input_cumheights + numerator / denominator
    derivative_numerator = input_delta.pow(2) * (
        input_derivatives_plus_one * theta.pow(2) + 2 * input_delta * theta_one_minus_theta +
        input_derivatives * (1 - theta).pow(2))
    logabsdet = torch.log(derivative_numerator) - 2 * torch.log(denominator)
    return outputs, logabsdet


def unconstrained_rational_quadratic_spline(inputs, unnormalized_widths, unnormalized_heights,
                                            unnormalized_derivatives, inverse, tail_bound,
                                            min_bin_width=DEFAULT_MIN_BIN_WIDTH,
                                            min_bin_height=DEFAULT_MIN_BIN_HEIGHT,
                                            min_derivative=DEFAULT_MIN_DERIVATIVE):
    """RQ lines 13-61 with tails="linear"."""
    inside_interval_mask = (inputs >= -tail_bound) & (inputs <= tail_bound)  # RQ lines 25-26
    outside_interval_mask = ~inside_interval_mask
    outputs = torch.zeros_like(inputs)  # RQ lines 28-29
    logabsdet = torch.zeros_like(inputs)
    # RQ lines 32-35: the end derivatives' padding, min_derivative + softplus(constant) = 1.
    unnormalized_derivatives = F.pad(unnormalized_derivatives, pad=(1, 1))
    constant = np.log(np.exp(1 - min_derivative) - 1)
    unnormalized_derivatives[..., 0] = constant
    unnormalized_derivatives[..., -1] = constant
    outputs[outside_interval_mask] = inputs[outside_interval_mask]  # RQ lines 37-38
    logabsdet[outside_interval_mask] = 0
    if torch.any(inside_interval_mask):  # RQ lines 42-59
        outputs[inside_interval_mask], logabsdet[inside_interval_mask] = rational_quadratic_spline(
            inputs=inputs[inside_interval_mask],
            unnormalized_widths=unnormalized_widths[inside_interval_mask, :],
            unnormalized_heights=unnormalized_heights[inside_interval_mask, :],
            unnormalized_derivatives=unnormalized_derivatives[inside_interval_mask, :],
            inverse=inverse, left=-tail_bound, right=tail_bound, bottom=-tail_bound,
            top=tail_bound, min_bin_width=min_bin_width, min_bin_height=min_bin_height,
            min_derivative=min_derivative)
    return outputs, logabsdet


def spline_nchw(x, params, bins, bound, inverse, temperature=1.0):
    """The C++ op's layout: params B x C (3K-1) x H x W reshaped as CPL lines 200-206
    (B x C x H x W x 3K-1) and split as CPL lines 471-474; the width and height logits divided
    by the temperature as CPL lines 476-481 divide them by sqrt(hidden). Returns y and the
    log-det per element."""
    b, c, h, w = x.shape
    p = params.reshape(b, c, -1, h, w).permute(0, 1, 3, 4, 2)
    assert p.shape[-1] == 3 * bins - 1  # CPL line 467: num_bins * 3 - 1 with linear tails
    return unconstrained_rational_quadratic_spline(
        x, p[..., :bins] / temperature, p[..., bins:2 * bins] / temperature, p[..., 2 * bins:],
        inverse, bound)


def knots(params, bins, bound, which, min_size=DEFAULT_MIN_BIN_WIDTH):
    """The knots (K + 1, last axis) of every element: which = 0 widths (x), 1 heights (y)."""
    b, h, w = params.shape[0], params.shape[2], params.shape[3]
    c = params.shape[1] // (3 * bins - 1)
    u = params.reshape(b, c, -1, h, w).permute(0, 1, 3, 4, 2)[..., which * bins:(which + 1) * bins]
    sizes = min_size + (1 - min_size * bins) * F.softmax(u, dim=-1)
    cum = F.pad(torch.cumsum(sizes, dim=-1), pad=(1, 0), value=0.0) * 2 * bound - bound
    cum[..., 0], cum[..., -1] = -bound, bound
    return cum


def flat(t):
    return t.detach().reshape(-1).tolist()


def op_case(inverse, seed, bins=5, bound=2.0):
    g = torch.Generator().manual_seed(seed)
    shape = (2, 2, 3, 8)
    n = int(np.prod(shape))
    params = torch.randn(shape[0], shape[1] * (3 * bins - 1), shape[2], shape[3], generator=g,
                         dtype=torch.float64) * 1.5
    with torch.no_grad():
        kn = knots(params, bins, bound, 1 if inverse else 0).reshape(n, bins + 1)
    x = (torch.rand(n, generator=g, dtype=torch.float64) * 2.6 - 1.3) * bound
    # Entries 0..3 at +-B and just outside; 4..33 1e-9 on either side of an inner knot. Not on
    # one: the bin, and with it the log-det's derivative (which jumps there), would hang on the
    # last bit of the knot, and torch's vectorised exp rounds differently from libm's.
    x[0], x[1], x[2], x[3] = -bound, bound, -bound - 1e-9, bound + 1e-9
    for i in range(4, 34):
        j = 1 + (i % (bins - 1))
        x[i] = kn[i, j] + (1 if (i // (bins - 1)) % 2 else -1) * 1e-9
    x = x.reshape(shape).clone().requires_grad_(True)
    params.requires_grad_(True)
    y, logabsdet = spline_nchw(x, params, bins, bound, inverse)
    logdet = logabsdet.sum(1, keepdim=True)
    g_y = torch.randn(y.shape, generator=g, dtype=torch.float64)
    g_ld = torch.randn(logdet.shape, generator=g, dtype=torch.float64)
    ((y * g_y).sum() + (logdet * g_ld).sum()).backward()
    return {"inverse": inverse, "bins": bins, "bound": bound, "shape": list(shape),
            "x": flat(x), "params": flat(params), "y": flat(y), "logabsdet": flat(logabsdet),
            "logdet": flat(logdet), "g_y": flat(g_y), "g_logdet": flat(g_ld),
            "grad_x": flat(x.grad), "grad_params": flat(params.grad)}


class ResidualSubnet(nn.Module):
    """layers/subnets.h's ResidualSubnet (hid = C1, no biases), under the C++ child names."""

    def __init__(self, c_in, c_out):
        super().__init__()
        self.n1, self.c1 = nn.GroupNorm(1, c_in), nn.Conv2d(c_in, c_in, 3, padding=1, bias=False)
        self.n2, self.c2 = nn.GroupNorm(1, c_in), nn.Conv2d(c_in, c_in, 1, bias=False)
        self.n3, self.c3 = nn.GroupNorm(1, c_in), nn.Conv2d(c_in, c_in, 3, padding=1, bias=False)
        self.out = nn.Conv2d(c_in, c_out, 1, bias=False)

    def forward(self, x):
        h = self.c1(F.relu(self.n1(x)))
        h = self.c2(F.relu(self.n2(h)))
        h = self.c3(F.relu(self.n3(h)))
        return self.out(h + x)


def coupling(subnet, x, bins, bound, inverse):
    """layers/spline_coupling.h: x1 = x[:, :C1] conditions (CPL lines 81-84 with the mask
    0..0 1..1), y2 = RQS(x2; subnet(x1)), temperature sqrt(hidden = C1) (CPL lines 476-481);
    the log-det summed over channels per pixel (CPL line 214 sums it over all but the batch)."""
    c = x.shape[1]
    c1 = c - c // 2
    x1, x2 = x[:, :c1], x[:, c1:]
    y2, logabsdet = spline_nchw(x2, subnet(x1), bins, bound, inverse, math.sqrt(c1))
    return torch.cat([x1, y2], 1), logabsdet.sum(1, keepdim=True)


def layer_case(seed=3, channels=6, bins=5, bound=2.5):
    g = torch.Generator().manual_seed(seed)
    c1, c2 = channels - channels // 2, channels // 2
    subnet = ResidualSubnet(c1, c2 * (3 * bins - 1)).double()
    with torch.no_grad():
        for p in subnet.parameters():
            p.copy_(torch.randn(p.shape, generator=g, dtype=torch.float64) * 0.4)
        for n in (subnet.n1, subnet.n2, subnet.n3):
            n.weight.add_(1.0)
    shape = (2, channels, 3, 4)
    x = (torch.randn(shape, generator=g, dtype=torch.float64) * 1.5).requires_grad_(True)
    y, logdet = coupling(subnet, x, bins, bound, inverse=False)
    with torch.no_grad():
        x_back, logdet_back = coupling(subnet, y, bins, bound, inverse=True)
    g_y = torch.randn(y.shape, generator=g, dtype=torch.float64)
    g_ld = torch.randn(logdet.shape, generator=g, dtype=torch.float64)
    ((y * g_y).sum() + (logdet * g_ld).sum()).backward()
    grads = {"subnet." + n: flat(p.grad) for n, p in subnet.named_parameters()}
    subnet.zero_grad()
    # The inverse's gradients at an input of its own.
    z = (torch.randn(shape, generator=g, dtype=torch.float64) * 1.5).requires_grad_(True)
    x_inv, logdet_inv = coupling(subnet, z, bins, bound, inverse=True)
    g_x = torch.randn(x_inv.shape, generator=g, dtype=torch.float64)
    g_ld_inv = torch.randn(logdet_inv.shape, generator=g, dtype=torch.float64)
    ((x_inv * g_x).sum() + (logdet_inv * g_ld_inv).sum()).backward()
    inv_grads = {"subnet." + n: flat(p.grad) for n, p in subnet.named_parameters()}
    params = {"subnet." + n: {"shape": list(p.shape), "values": flat(p)}
              for n, p in subnet.named_parameters()}
    return {"channels": channels, "bins": bins, "bound": bound, "subnet": "residual",
            "shape": list(shape), "params": params, "x": flat(x), "y": flat(y),
            "logdet": flat(logdet), "x_back": flat(x_back), "logdet_back": flat(logdet_back),
            "g_y": flat(g_y), "g_logdet": flat(g_ld), "grad_x": flat(x.grad),
            "grad_params": grads, "inverse": {
                "z": flat(z), "x": flat(x_inv), "logdet": flat(logdet_inv), "g_x": flat(g_x),
                "g_logdet": flat(g_ld_inv), "grad_z": flat(z.grad), "grad_params": inv_grads}}


def main():
    fx = {"op": [op_case(False, 1), op_case(True, 2)], "layer": layer_case(),
          "torch": torch.__version__}
    path = os.path.join(HERE, "fixtures", "spline.json")
    with open(path, "w") as f:
        json.dump(fx, f)
    print("wrote", path)


if __name__ == "__main__":
    main()
