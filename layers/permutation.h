#ifndef FLOWCLAS_LAYERS_PERMUTATION_H_
#define FLOWCLAS_LAYERS_PERMUTATION_H_

// A fixed random channel permutation (FrEIA PermuteRandom): y[:, c] = x[:, perm[c]].
//
// The permutation is drawn once from `seed` (std::mt19937_64 + Fisher-Yates) and saved with the
// model, so a loaded model permutes exactly as the trained one did. Volume preserving: logdet = 0.
// Inverse: x[:, perm[c]] = y[:, c], i.e. a gather with the inverse permutation.

#include <cstdint>
#include <vector>

#include "layers/flow_layer.h"

namespace flowclas {

template <typename T>
class Permutation : public FlowLayerBase<Permutation<T>, T> {
 public:
  Permutation(int64_t channels, uint64_t seed);

  std::string Name() const override { return "Permutation"; }
  const std::vector<int64_t>& permutation() const { return perm_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 protected:
  void SaveExtraState(Archive* archive, const std::string& prefix) const override;
  void LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) override;

 private:
  void SetPermutation(std::vector<int64_t> perm);
  std::vector<int64_t> perm_, inverse_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_PERMUTATION_H_
