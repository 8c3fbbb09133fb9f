#ifndef FLOWCLAS_GRAPH_OPS_GATHER_ROWS_H_
#define FLOWCLAS_GRAPH_OPS_GATHER_ROWS_H_

// GatherRows: pick pixel vectors out of an N x C matrix by row index (InfoNCE samples its anchors
// and contrast set this way from the (B*H*W) x C' projections).
//
//   y = GatherRows(x, idx)    x: N x C,  idx: K indices in [0, N) (repeats allowed),  y: K x C
//   y[k, :] = x[idx[k], :]                g_x[idx[k], :] += g[k, :]  (repeats add up)
//
// It is Gather(x, 0, idx) (graph/ops/channels.h) restricted to matrices; each row is one
// contiguous copy. X is Var<T> (taped) or Tensor<S> (the bare kernel).

#include <cstdint>
#include <string>
#include <vector>

#include "graph/ops/channels.h"

namespace flowclas {

template <typename X>
X GatherRows(const X& x, const std::vector<int64_t>& index) {
  if (x.shape().rank() != 2) ThrowShapeError("GatherRows", "needs an N x C matrix", x.shape());
  for (int64_t k : index)
    if (k < 0 || k >= x.shape()[0])
      ThrowShapeError("GatherRows", "row index " + std::to_string(k) + " out of range", x.shape());
  return Gather(x, 0, index);
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_GATHER_ROWS_H_
