#include "optim/clip.h"

#include <cmath>

namespace flowclas {

template <typename T>
double GradNorm(const std::vector<Var<T>>& params) {
  double sq = 0;
  for (const auto& p : params)
    if (p.has_grad()) sq += p.grad().Vector().template cast<double>().squaredNorm();
  return std::sqrt(sq);
}

template <typename T>
double ClipGradNorm(const std::vector<Var<T>>& params, double max_norm) {
  const double norm = GradNorm(params);
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1)
    for (const auto& p : params)
      if (p.has_grad()) p.GradBuffer().Vector() *= static_cast<T>(coef);
  return norm;
}

template double GradNorm(const std::vector<Var<float>>&);
template double GradNorm(const std::vector<Var<double>>&);
template double ClipGradNorm(const std::vector<Var<float>>&, double);
template double ClipGradNorm(const std::vector<Var<double>>&, double);

}  // namespace flowclas
