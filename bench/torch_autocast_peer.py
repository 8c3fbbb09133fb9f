#!/usr/bin/env python3
"""The PyTorch peer (../shared/peers/torch_flowclas.py) under bf16 autocast: bf16 convolutions and
matrix products with f32 weights, what `torch.autocast("cpu", dtype=torch.bfloat16)` does on a CPU.
The bf16 counterpart of `train_step_peer --precision=bf16` (bench/compare_peer.py --precision=bf16).

The peer's own main() runs inside the autocast context, unchanged: its training step (forward,
backward, AdamW) and its single-image inference. Flags: the peer's.

One patch: PyTorch 1.13's CPU autocast leaves group_norm and layer_norm off its lists, so a bf16
convolution output reaches group_norm with f32 weights and fails ("expected scalar type BFloat16
but found Float"). Both run in f32 here, as CUDA autocast casts them (its fp32 list), which is
also what our bf16 mode does: only the convolutions' inputs are bf16.

    /usr/bin/python3 bench/torch_autocast_peer.py --channels 256 --iters 3
"""
import importlib.util
import os
import sys

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = os.environ.get("FLOWCLAS_TORCH_PEER",
                      os.path.join(HERE, "..", "..", "shared", "peers", "torch_flowclas.py"))


def f32_inputs(norm):
    def wrapped(input, *args, **kwargs):
        return norm(input.float(), *args, **kwargs)
    return wrapped


def main():
    if not os.path.exists(PEER):
        sys.exit(f"torch_autocast_peer: the PyTorch peer is not at {PEER} (set FLOWCLAS_TORCH_PEER)")
    F = torch.nn.functional
    F.group_norm, F.layer_norm = f32_inputs(F.group_norm), f32_inputs(F.layer_norm)
    spec = importlib.util.spec_from_file_location("torch_flowclas", PEER)
    peer = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(peer)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        peer.main()


if __name__ == "__main__":
    main()
