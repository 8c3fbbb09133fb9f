#ifndef FLOWCLAS_OPTIM_CLIP_H_
#define FLOWCLAS_OPTIM_CLIP_H_

// Global gradient-norm clipping, as torch.nn.utils.clip_grad_norm_:
//   n = sqrt(sum over all parameters of |g|^2);  if n > max_norm: g <- g * max_norm / (n + 1e-6)
// Returns n (before clipping). Parameters without a gradient are skipped.

#include <vector>

#include "graph/variable.h"

namespace flowclas {

template <typename T>
double ClipGradNorm(const std::vector<Var<T>>& params, double max_norm);

}  // namespace flowclas

#endif  // FLOWCLAS_OPTIM_CLIP_H_
