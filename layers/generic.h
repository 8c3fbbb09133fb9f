#ifndef FLOWCLAS_LAYERS_GENERIC_H_
#define FLOWCLAS_LAYERS_GENERIC_H_

// Layers are written once, generically, over the kinds of value of graph/value_kinds.h (Var<T>
// for training, Tensor<T>, Tensor<JetD1> and Tensor<JetD8> for the gradient checks). Every graph
// op exists for all of them with one name, so a layer's body
//   template <typename X> X Apply(const X& x, const ParamList<X>& p) const
// is just ops. Its parameters arrive as a ParamList<X>: the module's own parameters in registration
// order, then each child's, so a test can substitute any values (and differentiate them).

#include <cstddef>
#include <vector>

#include "graph/value_kinds.h"

namespace flowclas {

// A read-only view of consecutive parameter values.
template <typename X>
class ParamList {
 public:
  ParamList() = default;
  explicit ParamList(const std::vector<X>& values) : data_(values.data()), size_(values.size()) {}
  ParamList(const X* data, size_t size) : data_(data), size_(size) {}

  const X& operator[](size_t i) const { return data_[i]; }
  size_t size() const { return size_; }
  ParamList Sub(size_t offset, size_t n) const { return ParamList(data_ + offset, n); }

 private:
  const X* data_ = nullptr;
  size_t size_ = 0;
};

// Parameters as X: the Vars themselves when taping, their values converted otherwise.
template <typename X, typename T>
std::vector<X> ParamsAs(const std::vector<Var<T>>& params) {
  if constexpr (std::is_same_v<X, Var<T>>) {
    return params;
  } else {
    std::vector<X> out;
    out.reserve(params.size());
    for (const auto& p : params) out.push_back(Constant<X>(p.value()));
    return out;
  }
}

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_GENERIC_H_
