#ifndef FLOWCLAS_GRAPH_OPS_LANE_SUM_H_
#define FLOWCLAS_GRAPH_OPS_LANE_SUM_H_

// LaneSum(n, term): sum_{i < n} term(i), added in kSumLanes independent partial sums.
//
// A plain `for (i) s += x[i]` is one long dependency chain: every add waits for the previous one
// (4 cycles for a double add), and the compiler may not reorder it into SIMD lanes because
// floating-point addition is not associative. Here lane l takes the terms i = l (mod kSumLanes)
// of the whole blocks, the lanes are then added pairwise in a fixed tree and the tail last, in
// order. The order depends only on n, never on threads or alignment, so a sum is bit-identical
// from run to run and for any thread count; it differs from the serial order by rounding only.
//
//   const A s = LaneSum<A>(v.inner, [&](int64_t i) { return A(px[i]); });
//
// `term` must be cheap and side-effect free (it is inlined and vectorised). Works for any A
// that has A(0) and +, jets included.

#include <cstdint>

namespace flowclas {

inline constexpr int kSumLanes = 16;

template <typename A, typename Term>
A LaneSum(int64_t n, const Term& term) {
  A lane[kSumLanes];
  for (int l = 0; l < kSumLanes; ++l) lane[l] = A(0);
  int64_t i = 0;
  for (; i + kSumLanes <= n; i += kSumLanes)
    for (int l = 0; l < kSumLanes; ++l) lane[l] += term(i + l);
  for (int width = kSumLanes / 2; width > 0; width /= 2)
    for (int l = 0; l < width; ++l) lane[l] += lane[l + width];
  A s = lane[0];
  for (; i < n; ++i) s += term(i);
  return s;
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_LANE_SUM_H_
