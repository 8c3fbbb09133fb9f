#ifndef FLOWCLAS_GRAPH_SCALAR_H_
#define FLOWCLAS_GRAPH_SCALAR_H_

// The scalar types every op is compiled for, and how to read a plain value out of any of them.
//
//   float   training and inference
//   double  gradient checks and golden fixtures
//   JetD1   ceres::Jet<double, 1>: one forward-mode direction (the adjoint test <g, J u>)
//   JetD8   ceres::Jet<double, 8>: eight Jacobian columns at a time (the full-Jacobian test)
//
// Op kernels (functions on Tensor<S>) are instantiated for all four with
// FLOWCLAS_FOR_EACH_SCALAR; taped ops (functions on Var<T>) only for float and double with
// FLOWCLAS_FOR_EACH_REAL.

#include <ceres/jet.h>

namespace flowclas {

constexpr int kJetChunk = 8;
using JetD1 = ceres::Jet<double, 1>;
using JetD8 = ceres::Jet<double, kJetChunk>;

// The real part of a scalar: the value itself for float/double, .a for a jet. Kernels use it for
// control flow (comparisons, argmax, sorting) so that a jet follows the same branch as a double.
inline float RealPart(float x) { return x; }
inline double RealPart(double x) { return x; }
template <typename T, int N>
T RealPart(const ceres::Jet<T, N>& x) {
  return x.a;
}

}  // namespace flowclas

#define FLOWCLAS_FOR_EACH_REAL(M) M(float) M(double)
#define FLOWCLAS_FOR_EACH_SCALAR(M) \
  M(float) M(double) M(::flowclas::JetD1) M(::flowclas::JetD8)

#endif  // FLOWCLAS_GRAPH_SCALAR_H_
