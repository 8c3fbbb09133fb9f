#ifndef FLOWCLAS_GRAPH_NON_FINITE_ERROR_H_
#define FLOWCLAS_GRAPH_NON_FINITE_ERROR_H_

// NonFiniteError: a NaN or Inf where training cannot go on. Thrown by the objective
// (losses/hybrid_objective.h, naming the loss term: "L_con is NaN") before any Backward, and by AdamW
// (optim/adamw.h, naming the parameter) before any update. It lives in graph/ because both
// libraries throw it and neither may include the other (both stand on graph/ alone).

#include <stdexcept>

namespace flowclas {

class NonFiniteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_NON_FINITE_ERROR_H_
