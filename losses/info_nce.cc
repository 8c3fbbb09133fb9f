#include "losses/info_nce.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/gather_rows.h"
#include "graph/ops/matmul.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "graph/shape.h"

namespace flowclas {
namespace {

// Uniform in [0, n): rejection of the 2^64 mod n lowest draws removes the modulo bias, and unlike
// std::uniform_int_distribution the result is the same with every standard library.
uint64_t UniformBelow(uint64_t n, std::mt19937_64* rng) {
  const uint64_t threshold = (0 - n) % n;
  uint64_t x;
  do x = (*rng)(); while (x < threshold);
  return x % n;
}

// The first k entries of a uniformly random permutation of `pool` (partial Fisher-Yates).
std::vector<int64_t> SampleSubset(std::vector<int64_t> pool, int64_t k, std::mt19937_64* rng) {
  const int64_t n = static_cast<int64_t>(pool.size());
  for (int64_t i = 0; i < k; ++i)
    std::swap(pool[i], pool[i + static_cast<int64_t>(UniformBelow(n - i, rng))]);
  pool.resize(k);
  return pool;
}

}  // namespace

ContrastiveSets SampleContrastiveSets(const Tensor<uint8_t>& mix_labels,
                                      const Tensor<uint8_t>& out_labels, int64_t max_views,
                                      std::mt19937_64* rng) {
  std::vector<int64_t> mix_outlier, mix_inlier, out_object, out_background;
  const int64_t n_mix = mix_labels.numel();
  for (int64_t i = 0; i < n_mix; ++i) {
    if (mix_labels[i] == kOutlierLabel) mix_outlier.push_back(i);
    else if (mix_labels[i] != kVoidLabel) mix_inlier.push_back(i);
  }
  for (int64_t i = 0; i < out_labels.numel(); ++i) {
    if (out_labels[i] == kOutlierLabel) out_object.push_back(n_mix + i);
    else if (out_labels[i] != kVoidLabel) out_background.push_back(n_mix + i);
  }
  int64_t n = std::min({max_views, static_cast<int64_t>(mix_outlier.size()),
                        static_cast<int64_t>(mix_inlier.size()),
                        static_cast<int64_t>(out_object.size())});
  if (!out_background.empty()) n = std::min(n, static_cast<int64_t>(out_background.size()));
  ContrastiveSets sets;
  if (n <= 0) return sets;
  sets.mix_outlier = SampleSubset(std::move(mix_outlier), n, rng);
  sets.mix_inlier = SampleSubset(std::move(mix_inlier), n, rng);
  sets.out_object = SampleSubset(std::move(out_object), n, rng);
  if (!out_background.empty()) sets.out_background = SampleSubset(std::move(out_background), n, rng);
  return sets;
}

template <typename X>
X SupervisedInfoNce(const X& anchors, const std::vector<uint8_t>& anchor_labels, const X& contrast,
                    const std::vector<uint8_t>& contrast_labels, double tau) {
  if (anchors.shape().rank() != 2 || contrast.shape().rank() != 2 ||
      anchors.shape()[1] != contrast.shape()[1])
    ThrowShapeError("SupervisedInfoNce", "anchors and contrast must be M x C' and Nq x C'",
                    anchors.shape(), contrast.shape());
  const int64_t m = anchors.shape()[0], nq = contrast.shape()[0];
  if (static_cast<int64_t>(anchor_labels.size()) != m ||
      static_cast<int64_t>(contrast_labels.size()) != nq || nq < m)
    ThrowShapeError("SupervisedInfoNce",
                    "needs one label per row and the anchors as the contrast set's first rows",
                    anchors.shape(), contrast.shape());
  if (m == 0) return ZeroScalar<X>();
  const X s = MulScalar(MatMul(anchors, contrast, false, true), 1.0 / tau);  // M x Nq
  // The detached row max, from the real parts: a constant of the graph.
  const auto& sv = ValueOf(s);
  Tensor<double> row_max(Shape{m, 1}), neg_mask(Shape{m, nq}), pos_weight(Shape{m, nq});
  for (int64_t i = 0; i < m; ++i) {
    double mx = static_cast<double>(RealPart(sv[i * nq]));
    for (int64_t j = 1; j < nq; ++j) mx = std::max(mx, static_cast<double>(RealPart(sv[i * nq + j])));
    row_max[i] = mx;
    int64_t n_pos = 0;
    for (int64_t j = 0; j < nq; ++j) {
      const bool same = anchor_labels[i] == contrast_labels[j];
      neg_mask[i * nq + j] = same ? 0.0 : 1.0;
      n_pos += same && j != i;
    }
    // An anchor without positives contributes 0 (its numerator is empty), as the official clamp.
    const double inv = 1.0 / static_cast<double>(std::max<int64_t>(n_pos, 1));
    for (int64_t j = 0; j < nq; ++j)
      pos_weight[i * nq + j] = anchor_labels[i] == contrast_labels[j] && j != i ? inv : 0.0;
  }
  const X l = Sub(s, Constant<X>(row_max));
  const X e = Exp(l);
  const X neg = Sum(Mul(e, Constant<X>(neg_mask)), {1}, /*keepdim=*/true);  // M x 1
  const X log_prob = Sub(l, Log(Add(e, neg)));
  return MulScalar(Sum(Mul(log_prob, Constant<X>(pos_weight))), -1.0 / static_cast<double>(m));
}

template <typename X>
X ContrastiveLoss(const X& rows, const ContrastiveSets& sets, double tau) {
  const int64_t n = sets.n();
  if (n == 0) return ZeroScalar<X>();
  if (static_cast<int64_t>(sets.mix_inlier.size()) != n ||
      static_cast<int64_t>(sets.out_object.size()) != n ||
      (sets.uses_background() && static_cast<int64_t>(sets.out_background.size()) != n))
    throw std::invalid_argument("ContrastiveLoss: the sampled sets must all hold N = " +
                                std::to_string(n) + " rows");
  std::vector<int64_t> anchor_rows = sets.mix_outlier, contrast_rows;
  anchor_rows.insert(anchor_rows.end(), sets.mix_inlier.begin(), sets.mix_inlier.end());
  contrast_rows = anchor_rows;
  contrast_rows.insert(contrast_rows.end(), sets.out_object.begin(), sets.out_object.end());
  contrast_rows.insert(contrast_rows.end(), sets.out_background.begin(), sets.out_background.end());
  std::vector<uint8_t> anchor_labels(2 * n, 0), contrast_labels(contrast_rows.size(), 0);
  std::fill(anchor_labels.begin(), anchor_labels.begin() + n, 1);
  std::fill(contrast_labels.begin(), contrast_labels.begin() + n, 1);
  std::fill(contrast_labels.begin() + 2 * n, contrast_labels.begin() + 3 * n, 1);
  // Q is gathered directly from R (not as [A; ...]), so R receives both gradients through one
  // gather each; the values are the same rows.
  return SupervisedInfoNce(GatherRows(rows, anchor_rows), anchor_labels,
                           GatherRows(rows, contrast_rows), contrast_labels, tau);
}

#define FLOWCLAS_INSTANTIATE(X)                                                              \
  template X SupervisedInfoNce<X>(const X&, const std::vector<uint8_t>&, const X&,           \
                                  const std::vector<uint8_t>&, double);                      \
  template X ContrastiveLoss<X>(const X&, const ContrastiveSets&, double);
FLOWCLAS_FOR_EACH_VALUE(FLOWCLAS_INSTANTIATE)
#undef FLOWCLAS_INSTANTIATE

}  // namespace flowclas
