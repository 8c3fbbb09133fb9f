#include "losses/cross_entropy.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "graph/shape.h"

namespace flowclas {
namespace {

// Validates the shapes and labels; returns the number of non-ignored pixels.
int64_t CheckCrossEntropyInputs(const Shape& s, const Tensor<uint8_t>& labels,
                                const CrossEntropyOptions& options) {
  if (s.rank() != 4) ThrowShapeError("CrossEntropy", "logits must be B x K x H x W", s);
  if (labels.rank() != 3 || labels.dim(0) != s[0] || labels.dim(1) != s[2] || labels.dim(2) != s[3])
    ThrowShapeError("CrossEntropy", "labels must be B x H x W matching the logits", labels.shape(), s);
  int64_t n = 0;
  for (int64_t i = 0; i < labels.numel(); ++i) {
    const uint8_t y = labels[i];
    if (y == options.ignore_label) continue;
    if (y >= s[1])
      throw std::invalid_argument("CrossEntropy: label " + std::to_string(y) + " outside [0, " +
                                  std::to_string(s[1]) + ") and not the ignore label " +
                                  std::to_string(options.ignore_label));
    ++n;
  }
  return n;
}

}  // namespace

template <typename S>
Tensor<S> CrossEntropy(const Tensor<S>& logits, const Tensor<uint8_t>& labels,
                       const CrossEntropyOptions& options) {
  using std::exp;
  using std::log;
  const Shape& s = logits.shape();
  const int64_t n = CheckCrossEntropyInputs(s, labels, options);
  const int64_t batch = s[0], k_classes = s[1], hw = s[2] * s[3];
  // Float sums over millions of pixels accumulate in double.
  using Acc = std::conditional_t<std::is_same_v<S, float>, double, S>;
  Acc total(0);
  for (int64_t b = 0; b < batch; ++b) {
    const S* x = logits.data() + b * k_classes * hw;
    for (int64_t p = 0; p < hw; ++p) {
      const uint8_t y = labels[b * hw + p];
      if (y == options.ignore_label) continue;
      S m = x[p];
      for (int64_t k = 1; k < k_classes; ++k)
        if (RealPart(x[k * hw + p]) > RealPart(m)) m = x[k * hw + p];
      S sum(0);
      for (int64_t k = 0; k < k_classes; ++k) sum += exp(x[k * hw + p] - m);
      total += Acc(m + log(sum) - x[y * hw + p]);
    }
  }
  Tensor<S> out(Shape{});
  out[0] = n > 0 ? S(total / Acc(static_cast<double>(n))) : S(0);
  return out;
}

template <typename T>
Var<T> CrossEntropy(const Var<T>& logits, const Tensor<uint8_t>& labels,
                    const CrossEntropyOptions& options) {
  Var<T> out(CrossEntropy(logits.value(), labels, options));
  if (!NeedsGrad(logits)) return out;
  Record(out, [logits, labels, options](const Tensor<T>& g) {
    const Shape& s = logits.shape();
    const int64_t batch = s[0], k_classes = s[1], hw = s[2] * s[3];
    int64_t n = 0;
    for (int64_t i = 0; i < labels.numel(); ++i) n += labels[i] != options.ignore_label;
    if (n == 0) return;
    const double scale = static_cast<double>(g[0]) / static_cast<double>(n);
    Tensor<T>& g_x = logits.GradBuffer();
    std::vector<double> e(k_classes);
    for (int64_t b = 0; b < batch; ++b) {
      const T* x = logits.value().data() + b * k_classes * hw;
      T* gx = g_x.data() + b * k_classes * hw;
      for (int64_t p = 0; p < hw; ++p) {
        const uint8_t y = labels[b * hw + p];
        if (y == options.ignore_label) continue;
        double m = x[p], sum = 0;
        for (int64_t k = 1; k < k_classes; ++k) m = std::max(m, static_cast<double>(x[k * hw + p]));
        for (int64_t k = 0; k < k_classes; ++k) sum += e[k] = std::exp(x[k * hw + p] - m);
        for (int64_t k = 0; k < k_classes; ++k)
          gx[k * hw + p] += static_cast<T>(scale * (e[k] / sum - (k == y ? 1.0 : 0.0)));
      }
    }
  });
  return out;
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S)                                         \
  template Tensor<S> CrossEntropy<S>(const Tensor<S>&, const Tensor<uint8_t>&, \
                                     const CrossEntropyOptions&);
#define FLOWCLAS_INSTANTIATE_TAPED(T) \
  template Var<T> CrossEntropy<T>(const Var<T>&, const Tensor<uint8_t>&, const CrossEntropyOptions&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_TAPED)
#undef FLOWCLAS_INSTANTIATE_KERNEL
#undef FLOWCLAS_INSTANTIATE_TAPED

}  // namespace flowclas
