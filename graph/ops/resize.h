#ifndef FLOWCLAS_GRAPH_OPS_RESIZE_H_
#define FLOWCLAS_GRAPH_OPS_RESIZE_H_

// Spatial resizing of the last two dimensions (H, W) to an arbitrary H_out x W_out, with exactly
// torch.nn.functional.interpolate's semantics (size given, no scale_factor). Leading dimensions
// (B, C, ...) are carried through: x: [..., H, W] -> y: [..., H_out, W_out], rank 2 to 4.
//
// Bilinear, align_corners = false (the anomaly score's upsampling, the segmentation logits'):
//   per axis with scale = in / out:
//   src = max(0, (o + 0.5) * scale - 0.5),  i0 = floor(src),  i1 = min(i0 + 1, in - 1),
//   w1 = src - i0,  w0 = 1 - w1
//   y[o_h, o_w] = w0_h (w0_w x[i0_h, i0_w] + w1_w x[i0_h, i1_w])
//               + w1_h (w0_w x[i1_h, i0_w] + w1_w x[i1_h, i1_w])
//   g_x[i_h, i_w] += w_h w_w g[o_h, o_w]  over the four taps (the adjoint of the weights)
//
// Nearest (label downsampling), src = a source index per output index, scale = float(in / out):
//   NearestMode::kNearest       torch "nearest":       src = min(floor(o * scale), in - 1)
//                               (the top-left pixel of each cell: InfoNCE's labels)
//   NearestMode::kNearestExact  torch "nearest-exact": src = min(floor((o + 0.5) * scale), in - 1)
//                               (the centre pixel of each cell: the NLL's labels)
//   y[o_h, o_w] = x[src_h, src_w]              g_x[src_h, src_w] += g[o_h, o_w]
// The index arithmetic is done in float, as torch does, so the chosen pixels match torch's
// exactly (float rounding decides a few of them for sizes that do not divide).
//
// Both run separably with per-row and per-column indices and weights computed once per call:
// bilinear interpolates each needed input row horizontally once, then blends pairs of those rows,
// so the inner loops are contiguous.
//
// Every op exists for Var<T> (taped, T = float or double) and Tensor<S> (the bare kernel, any
// scalar including jets). ResizeNearest's kernel also takes integer label maps: Tensor<uint8_t>
// and Tensor<int32_t> (e.g. a B x H x W map of class ids with 254/255 kept as they are).

#include <cstdint>
#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

enum class NearestMode {
  kNearest,       // torch "nearest": floor(o * in / out)
  kNearestExact,  // torch "nearest-exact": floor((o + 0.5) * in / out)
};

// The two taps of one output index along one axis: y[o] = w0[o] x[i0[o]] + w1[o] x[i1[o]].
struct LinearTaps {
  std::vector<int64_t> i0, i1;
  std::vector<double> w0, w1;
};
// Bilinear (align_corners = false) taps for resizing an axis of in_size to out_size.
LinearTaps BilinearTaps(int64_t in_size, int64_t out_size);
// The source index of each of the out_size outputs along an axis of in_size.
std::vector<int64_t> NearestIndices(int64_t in_size, int64_t out_size, NearestMode mode);

template <typename S>
Tensor<S> ResizeBilinear(const Tensor<S>& x, int64_t height, int64_t width);
template <typename S>
Tensor<S> ResizeNearest(const Tensor<S>& x, int64_t height, int64_t width,
                        NearestMode mode = NearestMode::kNearest);

template <typename T>
Var<T> ResizeBilinear(const Var<T>& x, int64_t height, int64_t width);
template <typename T>
Var<T> ResizeNearest(const Var<T>& x, int64_t height, int64_t width,
                     NearestMode mode = NearestMode::kNearest);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_RESIZE_H_
