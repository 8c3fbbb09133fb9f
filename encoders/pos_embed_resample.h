#ifndef FLOWCLAS_ENCODERS_POS_EMBED_RESAMPLE_H_
#define FLOWCLAS_ENCODERS_POS_EMBED_RESAMPLE_H_

// Resampling DINOv2's position embedding from its pretraining grid (M x M, 37 x 37 for the
// released models) to the h x w patch grid of the input, exactly as PyTorch's
// F.interpolate(grid[1, D, M, M], mode="bicubic", align_corners=False, ...) does it: any input
// other than the pretraining size needs the position vectors of its own grid, and features that
// match the PyTorch model's need its exact resampling. Two modes:
//
//   offset > 0, no antialias (the models FlowCLAS uses, interpolate_offset = 0.1):
//     scale_factor s_y = (h + offset) / M; output row i samples source row
//     u = (i + 0.5) / s_y - 0.5 — the scale factor, not the size ratio, so an axis whose size does
//     not change is still resampled slightly. Weights: the cubic convolution kernel, a = -0.75,
//     on the four rows floor(u) - 1 .. floor(u) + 2, each clamped to [0, M - 1].
//   offset = 0, antialias (the hub's register models): size = (h, w); with r = M / h,
//     centre c = r (i + 0.5), support p = 2 max(r, 1); source rows j in
//     [trunc(c - p + 0.5), trunc(c + p + 0.5)) ∩ [0, M) get weight k((j - c + 0.5) / max(r, 1))
//     with the cubic kernel a = -0.5, and the weights of a row are normalised to sum 1.
//
// The 2-D resampling is separable: out[i][j] = sum_a sum_b W_y[i][a] W_x[j][b] grid[a][b].
// Computed in S (float as DINOv2 does it in float32; double for the double oracle path).

#include <vector>

#include "graph/tensor.h"

namespace flowclas::encoders {

// The out_size x in_size 1-D weight matrix of one axis (row-major).
template <typename S>
std::vector<S> BicubicWeights(int in_size, int out_size, double offset, bool antialias);

// grid: (M*M) x D, row-major tokens of the M x M grid. Returns (h*w) x D.
template <typename S>
Tensor<S> ResamplePosEmbed(const Tensor<S>& grid, int m, int h, int w, double offset,
                           bool antialias);

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_POS_EMBED_RESAMPLE_H_
