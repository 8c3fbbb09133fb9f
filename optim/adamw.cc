#include "optim/adamw.h"

#include <cmath>

namespace flowclas {

template <typename T>
AdamW<T>::AdamW(std::vector<ParamGroup<T>> groups, AdamWOptions options)
    : groups_(std::move(groups)), options_(options) {
  for (const auto& g : groups_) {
    if (!g.lr_scales.empty() && g.lr_scales.size() != g.params.size())
      throw std::invalid_argument("AdamW: " + std::to_string(g.lr_scales.size()) +
                                  " lr scales for a group of " + std::to_string(g.params.size()) +
                                  " parameters");
    for (double scale : g.lr_scales)
      if (!(scale > 0)) throw std::invalid_argument("AdamW: lr scales must be positive");
    m_.emplace_back();
    v_.emplace_back();
    t_.emplace_back(g.params.size(), 0);
    for (const auto& p : g.params) {
      if (!p.requires_grad())
        throw std::invalid_argument("AdamW: parameter '" + p.name() + "' does not require a gradient");
      m_.back().emplace_back(p.shape());
      v_.back().emplace_back(p.shape());
    }
  }
}

template <typename T>
void AdamW<T>::Step() {
  // Check first, update after: a bad gradient must not leave a half-updated model.
  for (const auto& g : groups_)
    for (const auto& p : g.params) {
      if (!p.has_grad()) continue;
      const Tensor<T>& grad = p.grad();
      for (int64_t i = 0; i < grad.numel(); ++i)
        if (!std::isfinite(grad[i]))
          throw NonFiniteError("AdamW: non-finite gradient in parameter '" + p.name() + "' (" +
                               std::to_string(grad[i]) + " at element " + std::to_string(i) +
                               "); parameters left unchanged");
    }
  ++step_;
  const double b1 = options_.beta1, b2 = options_.beta2, lr = options_.lr;
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    const ParamGroup<T>& group = groups_[gi];
    for (size_t pi = 0; pi < group.params.size(); ++pi) {
      Var<T> p = group.params[pi];
      if (!p.has_grad()) continue;
      const double t = static_cast<double>(++t_[gi][pi]);
      const double bias1 = 1 - std::pow(b1, t);
      const double bias2_sqrt = std::sqrt(1 - std::pow(b2, t));
      const double lr_p = group.lr_scales.empty() ? lr : lr * group.lr_scales[pi];
      const T decay = static_cast<T>(1 - lr_p * group.weight_decay);
      const T step_size = static_cast<T>(lr_p / bias1);
      const T* g = p.grad().data();
      T* x = p.mutable_value().data();
      T* m = m_[gi][pi].data();
      T* v = v_[gi][pi].data();
      for (int64_t i = 0, n = p.numel(); i < n; ++i) {
        x[i] *= decay;
        m[i] = static_cast<T>(b1) * m[i] + static_cast<T>(1 - b1) * g[i];
        v[i] = static_cast<T>(b2) * v[i] + static_cast<T>(1 - b2) * g[i] * g[i];
        const T denom = std::sqrt(v[i]) / static_cast<T>(bias2_sqrt) + static_cast<T>(options_.eps);
        x[i] -= step_size * m[i] / denom;
      }
    }
  }
}

template <typename T>
void AdamW<T>::ZeroGrad() {
  for (auto& g : groups_)
    for (auto& p : g.params) p.ZeroGrad();
}

template <typename T>
Archive AdamW<T>::State() const {
  Archive a;
  a.PutInts("step", {step_});
  std::vector<int64_t> t;
  for (const auto& group : t_) t.insert(t.end(), group.begin(), group.end());
  a.PutInts("parameter_steps", std::move(t));
  a.PutTensor("hyper", Tensor<double>(Shape{4}, std::vector<double>{options_.lr, options_.beta1,
                                                                    options_.beta2, options_.eps}));
  for (size_t gi = 0; gi < groups_.size(); ++gi)
    for (size_t pi = 0; pi < groups_[gi].params.size(); ++pi) {
      const std::string key = std::to_string(gi) + "." + std::to_string(pi);
      a.PutTensor("m." + key, m_[gi][pi]);
      a.PutTensor("v." + key, v_[gi][pi]);
    }
  return a;
}

template <typename T>
void AdamW<T>::LoadState(const Archive& state) {
  const int64_t step = state.GetInts("step").at(0);
  const Tensor<double> hyper = state.GetTensor<double>("hyper", Shape{4});
  std::vector<std::vector<Tensor<T>>> m = m_, v = v_;
  std::vector<std::vector<int64_t>> t = t_;
  size_t parameters = 0;
  for (const auto& g : groups_) parameters += g.params.size();
  const std::vector<int64_t>* saved_t =
      state.Has("parameter_steps") ? &state.GetInts("parameter_steps") : nullptr;
  if (saved_t && saved_t->size() != parameters)
    throw ArchiveError(state.source() + ": optimizer state has " + std::to_string(saved_t->size()) +
                       " parameter step counts for " + std::to_string(parameters) + " parameters");
  size_t flat = 0;
  for (size_t gi = 0; gi < groups_.size(); ++gi)
    for (size_t pi = 0; pi < groups_[gi].params.size(); ++pi, ++flat) {
      const std::string key = std::to_string(gi) + "." + std::to_string(pi);
      const Shape& s = groups_[gi].params[pi].shape();
      m[gi][pi] = state.GetTensor<T>("m." + key, s);
      v[gi][pi] = state.GetTensor<T>("v." + key, s);
      t[gi][pi] = saved_t ? (*saved_t)[flat] : step;
    }
  // Everything read and checked: commit.
  m_ = std::move(m);
  v_ = std::move(v);
  t_ = std::move(t);
  step_ = step;
  options_.lr = hyper[0];
  options_.beta1 = hyper[1];
  options_.beta2 = hyper[2];
  options_.eps = hyper[3];
}

template class AdamW<float>;
template class AdamW<double>;

}  // namespace flowclas
