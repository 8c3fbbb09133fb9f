#ifndef FLOWCLAS_LAYERS_MODULE_H_
#define FLOWCLAS_LAYERS_MODULE_H_

// Module<T>: named parameters, child modules, and saving/loading them with any extra state.
//
//   class MyLayer : public LayerBase<MyLayer<T>, T> {
//    public:
//     MyLayer() { w_ = this->AddParameter("weight", Tensor<T>(Shape{4, 4})); }
//     template <typename X> X Apply(const X& x, const ParamList<X>& p) const {
//       return MatMul(x, p[0]);   // p[0] is "weight" as X
//     }
//   };
//
// Parameters() lists the module's own parameters in registration order, then each child's
// (recursively, in the order the children were added); names are dotted paths
// ("flow.3.coupling.subnet.conv1.weight"). The same order is the ParamList a generic forward
// receives (layers/generic.h), and ChildParams() hands each child its slice.
//
// Saving writes every parameter and each module's extra state (Actnorm's "initialised" flag, a
// permutation, BatchNorm's running averages) into an Archive (graph/archive.h). Loading checks
// every entry — present, right shape — before changing anything, so a checkpoint from another
// configuration is refused whole, with the entry and both shapes named.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "graph/archive.h"
#include "layers/generic.h"

namespace flowclas {

template <typename T>
class Module {
 public:
  Module() = default;
  Module(const Module&) = delete;
  Module& operator=(const Module&) = delete;
  virtual ~Module() = default;

  virtual std::string Name() const = 0;

  std::vector<Var<T>> Parameters() const;
  std::vector<std::string> ParameterNames() const;
  int64_t NumParameters() const;  // scalars, summed over every parameter tensor
  size_t NumParameterTensors() const;
  void ZeroGrad() const;

  void Save(Archive* archive, const std::string& prefix = "") const;
  void Load(const Archive& archive, const std::string& prefix = "");

 protected:
  Var<T> AddParameter(const std::string& name, Tensor<T> init);
  template <typename M>
  M* AddChild(const std::string& name, std::unique_ptr<M> child) {
    M* raw = child.get();
    children_.emplace_back(name, std::move(child));
    return raw;
  }
  size_t NumOwnParameters() const { return params_.size(); }
  Module<T>& child(size_t i) const { return *children_[i].second; }
  // The slice of a full ParamList that belongs to child i.
  template <typename X>
  ParamList<X> ChildParams(const ParamList<X>& all, size_t i) const {
    size_t offset = params_.size();
    for (size_t c = 0; c < i; ++c) offset += children_[c].second->NumParameterTensors();
    return all.Sub(offset, children_[i].second->NumParameterTensors());
  }

  // Extra state beyond the parameters. LoadExtraState is called twice: first with commit =
  // false (check only, throw ArchiveError on anything wrong), then with commit = true.
  virtual void SaveExtraState(Archive* archive, const std::string& prefix) const {}
  virtual void LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) {}

 private:
  void CollectParameters(const std::string& prefix, std::vector<std::string>* names,
                         std::vector<Var<T>>* vars) const;
  void LoadRecursive(const Archive& archive, const std::string& prefix, bool commit);

  std::vector<std::pair<std::string, Var<T>>> params_;
  std::vector<std::pair<std::string, std::unique_ptr<Module<T>>>> children_;
};

// "prefix.name", or "name" for an empty prefix.
std::string JoinName(const std::string& prefix, const std::string& name);

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_MODULE_H_
