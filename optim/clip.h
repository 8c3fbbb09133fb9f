#ifndef FLOWCLAS_OPTIM_CLIP_H_
#define FLOWCLAS_OPTIM_CLIP_H_

// The global gradient norm n = sqrt(sum over all parameters of |g|^2), and clipping by it as
// torch.nn.utils.clip_grad_norm_:  if n > max_norm: g <- g * max_norm / (n + 1e-6).
// ClipGradNorm returns n (before clipping). Parameters without a gradient are skipped.

#include <vector>

#include "graph/variable.h"

namespace flowclas {

template <typename T>
double GradNorm(const std::vector<Var<T>>& params);
template <typename T>
double ClipGradNorm(const std::vector<Var<T>>& params, double max_norm);

}  // namespace flowclas

#endif  // FLOWCLAS_OPTIM_CLIP_H_
