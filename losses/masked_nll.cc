#include "losses/masked_nll.h"

#include <limits>
#include <string>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "graph/shape.h"

namespace flowclas {

template <typename X>
NllResult<X> MaskedNll(const X& log_pz, const X& logdet, const Tensor<uint8_t>& labels,
                       int64_t channels, const NllOptions& options) {
  const Shape& s = log_pz.shape();
  if (s.rank() != 4 || s[1] != 1) ThrowShapeError("MaskedNll", "log_pz must be B x 1 x h x w", s);
  if (logdet.shape() != s) ThrowShapeError("MaskedNll", "logdet must match log_pz", logdet.shape(), s);
  if (labels.rank() != 3 || labels.dim(0) != s[0])
    ThrowShapeError("MaskedNll", "labels must be B x H x W with log_pz's B", labels.shape(), s);
  const int64_t batch = s[0], h = s[2], w = s[3], n_pix = h * w;
  const Tensor<uint8_t> grid = DownsampleLabels(labels, h, w, NearestMode::kNearestExact);

  Tensor<double> mask(s), share(Shape{batch});
  int64_t selected = 0;
  for (int64_t b = 0; b < batch; ++b) {
    int64_t n_b = 0;
    for (int64_t p = 0; p < n_pix; ++p) {
      const uint8_t y = grid[b * n_pix + p];
      const bool on = options.pixels == NllPixels::kInliers ? IsInlierLabel(y) : y == kOutlierLabel;
      mask[b * n_pix + p] = on ? 1.0 : 0.0;
      n_b += on;
    }
    share[b] = static_cast<double>(n_b) / static_cast<double>(n_pix);
    selected += n_b;
  }
  const X m = Constant<X>(mask);
  X log_p_b;  // [B]: the per-image log-likelihood, -NLL_b
  if (options.logdet == NllLogDet::kOfficial) {
    log_p_b = Add(Sum(Mul(log_pz, m), {1, 2, 3}), Mul(Sum(logdet, {1, 2, 3}), Constant<X>(share)));
  } else {
    log_p_b = Sum(Mul(Add(log_pz, logdet), m), {1, 2, 3});
  }
  NllResult<X> r;
  r.loss = MulScalar(Mean(log_p_b), -1.0);
  r.selected_pixels = selected;
  r.nats_per_dim = selected > 0 ? ScalarValue(r.loss) * static_cast<double>(batch) /
                                      (static_cast<double>(channels) * static_cast<double>(selected))
                                : std::numeric_limits<double>::quiet_NaN();
  return r;
}

#define FLOWCLAS_INSTANTIATE(X)                                                                \
  template NllResult<X> MaskedNll<X>(const X&, const X&, const Tensor<uint8_t>&, int64_t, \
                                     const NllOptions&);
FLOWCLAS_FOR_EACH_VALUE(FLOWCLAS_INSTANTIATE)
#undef FLOWCLAS_INSTANTIATE

}  // namespace flowclas
