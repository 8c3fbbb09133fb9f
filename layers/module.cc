#include "layers/module.h"

namespace flowclas {

std::string JoinName(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

template <typename T>
Var<T> Module<T>::AddParameter(const std::string& name, Tensor<T> init) {
  Var<T> p = Var<T>::Parameter(std::move(init), name);
  params_.emplace_back(name, p);
  return p;
}

template <typename T>
void Module<T>::CollectParameters(const std::string& prefix, std::vector<std::string>* names,
                                  std::vector<Var<T>>* vars) const {
  for (const auto& [name, p] : params_) {
    if (names) names->push_back(JoinName(prefix, name));
    if (vars) vars->push_back(p);
  }
  for (const auto& [name, c] : children_) c->CollectParameters(JoinName(prefix, name), names, vars);
}

template <typename T>
std::vector<Var<T>> Module<T>::Parameters() const {
  std::vector<Var<T>> vars;
  CollectParameters("", nullptr, &vars);
  return vars;
}

template <typename T>
std::vector<std::string> Module<T>::ParameterNames() const {
  std::vector<std::string> names;
  CollectParameters("", &names, nullptr);
  return names;
}

template <typename T>
size_t Module<T>::NumParameterTensors() const {
  size_t n = params_.size();
  for (const auto& [name, c] : children_) n += c->NumParameterTensors();
  return n;
}

template <typename T>
int64_t Module<T>::NumParameters() const {
  int64_t n = 0;
  for (const auto& p : Parameters()) n += p.numel();
  return n;
}

template <typename T>
void Module<T>::ZeroGrad() const {
  for (const auto& p : Parameters()) p.ZeroGrad();
}

template <typename T>
void Module<T>::Save(Archive* archive, const std::string& prefix) const {
  for (const auto& [name, p] : params_) archive->PutTensor(JoinName(prefix, name), p.value());
  SaveExtraState(archive, prefix);
  for (const auto& [name, c] : children_) c->Save(archive, JoinName(prefix, name));
}

template <typename T>
void Module<T>::LoadRecursive(const Archive& archive, const std::string& prefix, bool commit) {
  for (auto& [name, p] : params_) {
    Tensor<T> value = archive.GetTensor<T>(JoinName(prefix, name), p.shape());
    if (commit) p.mutable_value() = std::move(value);
  }
  LoadExtraState(archive, prefix, commit);
  for (auto& [name, c] : children_) c->LoadRecursive(archive, JoinName(prefix, name), commit);
}

template <typename T>
void Module<T>::Load(const Archive& archive, const std::string& prefix) {
  LoadRecursive(archive, prefix, /*commit=*/false);
  LoadRecursive(archive, prefix, /*commit=*/true);
}

template class Module<float>;
template class Module<double>;

}  // namespace flowclas
