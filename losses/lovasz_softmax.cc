#include "losses/lovasz_softmax.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "graph/ops/softmax.h"
#include "graph/parallel.h"
#include "graph/shape.h"

namespace flowclas {
namespace {

// The loss, and (when `coeff` is given) d loss / d probs into *coeff (probs' shape, zero-filled).
template <typename S>
S LovaszImpl(const Tensor<S>& probs, const Tensor<uint8_t>& labels, const LovaszOptions& options,
             Tensor<S>* coeff) {
  const Shape& s = probs.shape();
  if (s.rank() != 4) ThrowShapeError("LovaszSoftmax", "probabilities must be B x K x H x W", s);
  if (labels.rank() != 3 || labels.dim(0) != s[0] || labels.dim(1) != s[2] || labels.dim(2) != s[3])
    ThrowShapeError("LovaszSoftmax", "labels must be B x H x W matching the probabilities",
                    labels.shape(), s);
  const int64_t batch = s[0], k_classes = s[1], hw = s[2] * s[3];
  // Kept pixels as offsets b * K * hw + p into channel 0 of probs, and their labels.
  std::vector<int64_t> offset;
  std::vector<uint8_t> y;
  std::vector<bool> present(k_classes, false);
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t p = 0; p < hw; ++p) {
      const uint8_t label = labels[b * hw + p];
      if (label == options.ignore_label) continue;
      if (label >= k_classes)
        throw std::invalid_argument("LovaszSoftmax: label " + std::to_string(label) +
                                    " outside [0, " + std::to_string(k_classes) +
                                    ") and not the ignore label " +
                                    std::to_string(options.ignore_label));
      offset.push_back(b * k_classes * hw + p);
      y.push_back(label);
      present[label] = true;
    }
  const int64_t n = static_cast<int64_t>(offset.size());
  const int64_t n_present = std::count(present.begin(), present.end(), true);
  if (n_present == 0) return S(0);
  const double w = options.normalization == LovaszNormalization::kNumClasses
                       ? 1.0 / static_cast<double>(k_classes)
                       : 1.0 / static_cast<double>(n_present);

  // Float sums over millions of pixels accumulate in double.
  using Acc = std::conditional_t<std::is_same_v<S, float>, double, S>;
  std::vector<Acc> per_class(k_classes, Acc(0));
  ParallelFor(k_classes, [&](int64_t c_begin, int64_t c_end) {
    std::vector<S> e(n);
    std::vector<int64_t> order(n);
    for (int64_t c = c_begin; c < c_end; ++c) {
      if (!present[c]) continue;
      double gts = 0;
      for (int64_t i = 0; i < n; ++i) {
        const S p = probs[offset[i] + c * hw];
        e[i] = y[i] == c ? S(1) - p : p;
        gts += y[i] == c;
      }
      std::iota(order.begin(), order.end(), int64_t{0});
      std::stable_sort(order.begin(), order.end(), [&e](int64_t a, int64_t b) {
        return RealPart(e[a]) > RealPart(e[b]);
      });
      // lovasz_grad along the sorted ground truth, in double (it is a constant of the order).
      double fg_cum = 0, bg_cum = 0, jaccard_prev = 0;
      Acc loss(0);
      for (int64_t k = 0; k < n; ++k) {
        const int64_t i = order[k];
        const bool fg = y[i] == c;
        fg_cum += fg;
        bg_cum += !fg;
        const double jaccard = 1.0 - (gts - fg_cum) / (gts + bg_cum);
        const double d = jaccard - jaccard_prev;
        jaccard_prev = jaccard;
        loss += Acc(e[i]) * Acc(d);
        if (coeff) (*coeff)[offset[i] + c * hw] = S(w * d * (fg ? -1.0 : 1.0));
      }
      per_class[c] = loss;
    }
  });
  Acc total(0);
  for (int64_t c = 0; c < k_classes; ++c) total += per_class[c];  // in class order: deterministic
  return S(total * Acc(w));
}

}  // namespace

template <typename S>
Tensor<S> LovaszSoftmaxFromProbabilities(const Tensor<S>& probs, const Tensor<uint8_t>& labels,
                                         const LovaszOptions& options) {
  Tensor<S> out(Shape{});
  out[0] = LovaszImpl<S>(probs, labels, options, nullptr);
  return out;
}

template <typename T>
Var<T> LovaszSoftmaxFromProbabilities(const Var<T>& probs, const Tensor<uint8_t>& labels,
                                      const LovaszOptions& options) {
  if (!NeedsGrad(probs)) return Var<T>(LovaszSoftmaxFromProbabilities(probs.value(), labels, options));
  Tensor<T> coeff(probs.shape());
  Tensor<T> value(Shape{});
  value[0] = LovaszImpl<T>(probs.value(), labels, options, &coeff);
  Var<T> out(std::move(value));
  Record(out, [probs, coeff](const Tensor<T>& g) {
    Tensor<T>& g_p = probs.GradBuffer();
    g_p.Vector() += g[0] * coeff.Vector();
  });
  return out;
}

template <typename X>
X LovaszSoftmax(const X& logits, const Tensor<uint8_t>& labels, const LovaszOptions& options) {
  return LovaszSoftmaxFromProbabilities(Softmax(logits, 1), labels, options);
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S)                                                   \
  template Tensor<S> LovaszSoftmaxFromProbabilities<S>(const Tensor<S>&,                 \
                                                       const Tensor<uint8_t>&, const LovaszOptions&);
#define FLOWCLAS_INSTANTIATE_TAPED(T)                                                      \
  template Var<T> LovaszSoftmaxFromProbabilities<T>(const Var<T>&, const Tensor<uint8_t>&, \
                                                    const LovaszOptions&);
#define FLOWCLAS_INSTANTIATE_X(X) \
  template X LovaszSoftmax<X>(const X&, const Tensor<uint8_t>&, const LovaszOptions&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_TAPED)
FLOWCLAS_FOR_EACH_VALUE(FLOWCLAS_INSTANTIATE_X)
#undef FLOWCLAS_INSTANTIATE_KERNEL
#undef FLOWCLAS_INSTANTIATE_TAPED
#undef FLOWCLAS_INSTANTIATE_X

}  // namespace flowclas
