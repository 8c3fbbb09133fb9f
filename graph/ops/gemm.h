#ifndef FLOWCLAS_GRAPH_OPS_GEMM_H_
#define FLOWCLAS_GRAPH_OPS_GEMM_H_

// Gemm: the one dense matrix product under MatMul and Conv2d, on raw row-major buffers.
//
//   C = op(A) op(B)          (accumulate = false)      op(X) = X or X^T
//   C = C + op(A) op(B)      (accumulate = true)
//
// C is m x n, op(A) is m x k, op(B) is k x n. Each matrix is row-major with a leading dimension
// (the distance between rows in elements), so a block of a larger matrix — a column slice of a
// feature map, say — is passed as a pointer and its parent's row stride, without a copy. A is
// stored m x k (lda >= k) or, transposed, k x m (lda >= m); likewise B.
//
// Two backends compute the same thing:
//   kEigen  Eigen's blocked GEMM. Every scalar (float, double, jets) goes here; it is the
//           reference the tests compare the fast path against.
//   kBlas   the libraries graph/CMakeLists.txt found, loaded on first use (dlopen): float products
//           go to oneDNN's sgemm (libdnnl, JIT AVX-512 kernels on any CPU that has them) or, without
//           it or with $FLOWCLAS_SGEMM=openblas, to OpenBLAS; double products to OpenBLAS (asked
//           for its AVX-512 kernels unless $OPENBLAS_CORETYPE is set), else Eigen. Both select
//           kernels at run time, which a portable build of Eigen (SSE2 only) cannot: 2.8x (AVX2) to
//           4.5x (AVX-512) faster. Why oneDNN first: docs/performance.md.
// The libraries are kept single-threaded: parallelism comes from ParallelFor (graph/parallel.h),
// which hands each thread whole blocks of C, so results do not depend on timing. Asynchronous
// signals are blocked on the calling thread for the length of each oneDNN product (its JIT kernels
// run with the stack pointer in a heap buffer, where a signal frame would land: gemm.cc,
// docs/robustness.md); one that arrives meanwhile is handled as the product returns.

#include <cstdint>

namespace flowclas {

enum class GemmBackend { kEigen, kBlas };

// True when oneDNN or OpenBLAS was found at build time and loads.
bool BlasAvailable();
// The backend float and double products use: kBlas by default when available, else kEigen.
GemmBackend ActiveGemmBackend();
// Throws std::invalid_argument when asked for kBlas without one. Not thread-safe against running
// products: set it at start-up (or in a test, around a computation).
void SetGemmBackend(GemmBackend backend);
// "eigen", or for kBlas the float library: "onednn" or "openblas".
const char* GemmBackendName(GemmBackend backend);

template <typename S>
void Gemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const S* a, int64_t lda,
          const S* b, int64_t ldb, bool accumulate, S* c, int64_t ldc);

// Gemm split over ParallelFor threads in contiguous blocks of rows of C (or of columns when C is
// wide and short); each element of C is one product over the full k by one thread, so the result
// never depends on timing. Small products run on the calling thread.
template <typename S>
void ParallelGemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const S* a,
                  int64_t lda, const S* b, int64_t ldb, bool accumulate, S* c, int64_t ldc);

// Switches the backend for its lifetime (tests use it to run the Eigen reference path).
class ScopedGemmBackend {
 public:
  explicit ScopedGemmBackend(GemmBackend backend) : saved_(ActiveGemmBackend()) {
    SetGemmBackend(backend);
  }
  ~ScopedGemmBackend() { SetGemmBackend(saved_); }
  ScopedGemmBackend(const ScopedGemmBackend&) = delete;
  ScopedGemmBackend& operator=(const ScopedGemmBackend&) = delete;

 private:
  GemmBackend saved_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_GEMM_H_
