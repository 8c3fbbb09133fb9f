#ifndef FLOWCLAS_GRAPH_OPS_LAYOUT_H_
#define FLOWCLAS_GRAPH_OPS_LAYOUT_H_

// Layout changes: the same values in another shape or order.
//
//   Reshape(x, shape)         same storage, new shape (equal numel)  g_x = g in x's shape
//   Transpose(x)              R x C -> C x R, y[c, r] = x[r, c]      g_x = Transpose(g)
//   NchwToRows(x)             B x C x H x W -> (B*H*W) x C,          g_x = RowsToNchw(g, B, H, W)
//                             y[(b*H + h)*W + w, c] = x[b, c, h, w]
//   RowsToNchw(x, B, H, W)    (B*H*W) x C -> B x C x H x W (inverse)  g_x = NchwToRows(g)
//
// NchwToRows is torch's x.permute(0, 2, 3, 1).reshape(-1, C): one row per pixel, the layout that
// per-pixel vector ops (InfoNCE's dot products, LayerNorm over channels) want. Transposes run in
// cache-sized tiles. Reshape shares the input's storage in the forward pass (ops never write into
// their inputs, so sharing is safe); it throws when the element counts differ.
//
// Every op exists for Var<T> (taped, T = float or double) and Tensor<S> (the bare kernel, any
// scalar including jets).

#include <cstdint>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> Reshape(const Tensor<S>& x, const Shape& shape);
template <typename S>
Tensor<S> Transpose(const Tensor<S>& x);
template <typename S>
Tensor<S> NchwToRows(const Tensor<S>& x);
template <typename S>
Tensor<S> RowsToNchw(const Tensor<S>& x, int64_t batch, int64_t height, int64_t width);

template <typename T>
Var<T> Reshape(const Var<T>& x, const Shape& shape);
template <typename T>
Var<T> Transpose(const Var<T>& x);
template <typename T>
Var<T> NchwToRows(const Var<T>& x);
template <typename T>
Var<T> RowsToNchw(const Var<T>& x, int64_t batch, int64_t height, int64_t width);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_LAYOUT_H_
