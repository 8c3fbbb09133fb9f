#include "layers/permutation.h"

#include <numeric>
#include <random>

#include "graph/ops/channels.h"
#include "layers/flow_registry.h"

namespace flowclas {

template <typename T>
Permutation<T>::Permutation(int64_t channels, uint64_t seed) {
  std::vector<int64_t> perm(channels);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(seed);
  for (int64_t i = channels - 1; i > 0; --i) {
    std::uniform_int_distribution<int64_t> pick(0, i);
    std::swap(perm[i], perm[pick(rng)]);
  }
  SetPermutation(std::move(perm));
}

template <typename T>
void Permutation<T>::SetPermutation(std::vector<int64_t> perm) {
  perm_ = std::move(perm);
  inverse_.assign(perm_.size(), 0);
  for (size_t c = 0; c < perm_.size(); ++c) inverse_[perm_[c]] = static_cast<int64_t>(c);
}

template <typename T>
template <typename X>
FlowResult<X> Permutation<T>::ApplyForward(const X& x, const ParamList<X>&) const {
  return {Gather(x, 1, perm_), ZeroLogdetMap(x)};
}

template <typename T>
template <typename X>
FlowResult<X> Permutation<T>::ApplyInverse(const X& y, const ParamList<X>&) const {
  return {Gather(y, 1, inverse_), ZeroLogdetMap(y)};
}

template <typename T>
void Permutation<T>::SaveExtraState(Archive* archive, const std::string& prefix) const {
  archive->PutInts(JoinName(prefix, "perm"), perm_);
}

template <typename T>
void Permutation<T>::LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) {
  const std::vector<int64_t>& perm = archive.GetInts(JoinName(prefix, "perm"));
  std::vector<bool> seen(perm_.size(), false);
  bool ok = perm.size() == perm_.size();
  for (size_t i = 0; ok && i < perm.size(); ++i) {
    ok = perm[i] >= 0 && perm[i] < static_cast<int64_t>(perm.size()) && !seen[perm[i]];
    if (ok) seen[perm[i]] = true;
  }
  if (!ok)
    throw ArchiveError(archive.source() + ": '" + JoinName(prefix, "perm") +
                       "' is not a permutation of " + std::to_string(perm_.size()) + " channels");
  if (commit) SetPermutation(perm);
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(Permutation)

const FlowLayerType& PermutationType() {
  static const FlowLayerType type = MakeFlowLayerType<NoLayerOptions>(
      {"permute", "permute",
       "a fixed random channel permutation (FrEIA's PermuteRandom), drawn from seed + block"},
      NoLayerFields, AcceptAll, [](auto tag, const NoLayerOptions&, const FlowLayerBuild& b) {
        return std::make_unique<Permutation<typename decltype(tag)::type>>(b.channels,
                                                                           b.seed + b.block);
      });
  return type;
}

}  // namespace flowclas
