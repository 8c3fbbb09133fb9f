#include "layers/invconv.h"

#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "graph/ops/conv2d.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/layout.h"
#include "graph/ops/reduce.h"
#include "layers/flow_registry.h"

namespace flowclas {

template <typename T>
InvConv<T>::InvConv(int64_t channels, std::mt19937_64* rng) : channels_(channels) {
  if (channels < 1)
    throw std::invalid_argument("InvConv: needs at least 1 channel, got " +
                                std::to_string(channels));
  const int64_t c = channels;
  std::normal_distribution<double> normal;
  Eigen::MatrixXd gaussian(c, c);
  for (int64_t i = 0; i < c; ++i)
    for (int64_t j = 0; j < c; ++j) gaussian(i, j) = normal(*rng);
  const Eigen::MatrixXd w0 = Eigen::HouseholderQR<Eigen::MatrixXd>(gaussian).householderQ();
  // Eigen's P_e W0 = L U: row i of W0 is row indices[i] of L U, so perm = indices.
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(w0);
  const Eigen::MatrixXd& packed = lu.matrixLU();  // L below the diagonal, U on and above it
  Tensor<T> l(Shape{c, c}), u(Shape{c, c}), log_s(Shape{c});
  for (int64_t i = 0; i < c; ++i) {
    fixed_.perm.push_back(lu.permutationP().indices()[i]);
    fixed_.sign.push_back(packed(i, i) < 0 ? -1 : 1);
    log_s[i] = static_cast<T>(std::log(std::abs(packed(i, i))));
    for (int64_t j = 0; j < i; ++j) l[i * c + j] = static_cast<T>(packed(i, j));
    for (int64_t j = i + 1; j < c; ++j) u[i * c + j] = static_cast<T>(packed(i, j));
  }
  this->AddParameter("l", l);
  this->AddParameter("u", u);
  this->AddParameter("log_s", log_s);
}

namespace {

// Glow's conv2d(x, reshape(m, [1, 1, C, C])) in NCHW: a 1x1 Conv2d with kernel m^T.
template <typename X>
X GlowConv1x1(const X& x, const X& m) {
  const int64_t c = m.shape()[0];
  return Conv2d(x, Reshape(Transpose(m), Shape{c, c, 1, 1}));
}

}  // namespace

template <typename T>
template <typename X>
FlowResult<X> InvConv<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  const X w = LuWeight(p[0], p[1], p[2], fixed_);
  return {GlowConv1x1(x, w), Add(ZeroLogdetMap(x), Sum(p[2], {0}, /*keepdim=*/true))};
}

template <typename T>
template <typename X>
FlowResult<X> InvConv<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  const X w_inv = LuWeightInverse(p[0], p[1], p[2], fixed_);
  return {GlowConv1x1(y, w_inv), Sub(ZeroLogdetMap(y), Sum(p[2], {0}, /*keepdim=*/true))};
}

template <typename T>
void InvConv<T>::SaveExtraState(Archive* archive, const std::string& prefix) const {
  archive->PutInts(JoinName(prefix, "perm"), fixed_.perm);
  archive->PutInts(JoinName(prefix, "sign"), fixed_.sign);
}

template <typename T>
void InvConv<T>::LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) {
  const LuFixedFactors fixed{archive.GetInts(JoinName(prefix, "perm")),
                             archive.GetInts(JoinName(prefix, "sign"))};
  const std::string why = LuFixedFactorsError(fixed, channels_);
  if (!why.empty())
    throw ArchiveError(archive.source() + ": InvConv" +
                       (prefix.empty() ? "" : " '" + prefix + "'") + ": " + why);
  if (commit) fixed_ = fixed;
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(InvConv)

const FlowLayerType& InvConvType() {
  static const FlowLayerType type = MakeFlowLayerType<NoLayerOptions>(
      {"invconv", "invconv",
       "Glow's invertible 1x1 convolution in the LU form W = P L U (P and sign(diag U) fixed)"},
      NoLayerFields, AcceptAll, [](auto tag, const NoLayerOptions&, const FlowLayerBuild& b) {
        return std::make_unique<InvConv<typename decltype(tag)::type>>(b.channels, b.rng);
      });
  return type;
}

}  // namespace flowclas
