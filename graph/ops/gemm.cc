#include "graph/ops/gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <type_traits>

#include "graph/parallel.h"
#include "graph/scalar.h"

#ifdef FLOWCLAS_OPENBLAS_PATH
#include <cblas.h>  // for the function types only: the library is dlopen()ed
#endif
#if defined(FLOWCLAS_OPENBLAS_PATH) || defined(FLOWCLAS_DNNL_PATH)
#define FLOWCLAS_LIBRARY_GEMM 1
#include <dlfcn.h>

#include <cstdlib>

#include "graph/ops/onednn.h"
#endif

namespace flowclas {
namespace {

template <typename S>
void EigenGemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const S* a, int64_t lda,
               const S* b, int64_t ldb, bool accumulate, S* c, int64_t ldc) {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using ConstMap = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
  const ConstMap A(a, trans_a ? k : m, trans_a ? m : k, Eigen::OuterStride<>(lda));
  const ConstMap B(b, trans_b ? n : k, trans_b ? k : n, Eigen::OuterStride<>(ldb));
  Eigen::Map<Mat, 0, Eigen::OuterStride<>> C(c, m, n, Eigen::OuterStride<>(ldc));
  if (!accumulate) C.setZero();
  if (trans_a && trans_b)
    C.noalias() += A.transpose() * B.transpose();
  else if (trans_a)
    C.noalias() += A.transpose() * B;
  else if (trans_b)
    C.noalias() += A * B.transpose();
  else
    C.noalias() += A * B;
}

// OpenBLAS, loaded on first use. Why dlopen rather than linking: OpenBLAS picks its kernels in a
// load-time constructor from the CPU it recognises or from $OPENBLAS_CORETYPE. 0.3.21 (Debian 12)
// predates AMD Zen 4/5 and runs its AVX2 "Haswell" kernels there, 1.7x slower than its AVX-512
// "SkylakeX" ones (measured on this Zen 5, 85 vs 141 GFLOP/s on one core); loading it ourselves
// lets us set the variable first. A user's own $OPENBLAS_CORETYPE is left alone.
#ifdef FLOWCLAS_OPENBLAS_PATH
using SgemmFn = decltype(&cblas_sgemm);
using DgemmFn = decltype(&cblas_dgemm);
#else
using SgemmFn = void (*)();
using DgemmFn = void (*)();
#endif
struct Blas {
  SgemmFn sgemm = nullptr;  // OpenBLAS
  DgemmFn dgemm = nullptr;  // OpenBLAS
#ifdef FLOWCLAS_DNNL_PATH
  const OneDnn* dnnl = nullptr;  // float products go here when it loaded (graph/ops/onednn.h)
#endif
};

#ifdef FLOWCLAS_OPENBLAS_PATH
void LoadOpenBlas(Blas* blas) {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
    setenv("OPENBLAS_CORETYPE", "SkylakeX", /*overwrite=*/0);
  void* lib = dlopen(FLOWCLAS_OPENBLAS_PATH, RTLD_NOW | RTLD_LOCAL);
  if (!lib) return;  // not installed where it was at build time
  using SetThreads = void (*)(int);
  const auto set_threads = reinterpret_cast<SetThreads>(dlsym(lib, "openblas_set_num_threads"));
  const auto sgemm = reinterpret_cast<SgemmFn>(dlsym(lib, "cblas_sgemm"));
  const auto dgemm = reinterpret_cast<DgemmFn>(dlsym(lib, "cblas_dgemm"));
  if (!set_threads || !sgemm || !dgemm) return;
  // OpenBLAS's own threads would fight ParallelFor's for the same cores.
  set_threads(1);
  blas->sgemm = sgemm;
  blas->dgemm = dgemm;
}
#endif

Blas LoadBlas() {
  Blas blas;
#ifdef FLOWCLAS_OPENBLAS_PATH
  LoadOpenBlas(&blas);
#endif
#ifdef FLOWCLAS_DNNL_PATH
  blas.dnnl = LoadedOneDnn();
#endif
  return blas;
}

const Blas& GetBlas() {
  static const Blas blas = LoadBlas();
  return blas;
}

bool UseOneDnn() {
#ifdef FLOWCLAS_DNNL_PATH
  return GetBlas().dnnl != nullptr;
#else
  return false;
#endif
}

// -1 until first asked: the default depends on whether the library loads.
std::atomic<int> active_backend{-1};

#ifdef FLOWCLAS_LIBRARY_GEMM
void BlasGemm(bool ta, bool tb, int64_t m, int64_t n, int64_t k, const float* a, int64_t lda,
              const float* b, int64_t ldb, bool accumulate, float* c, int64_t ldc) {
  const Blas& blas = GetBlas();
#ifdef FLOWCLAS_DNNL_PATH
  if (UseOneDnn()) {
    SingleThreadedOneDnn(*blas.dnnl);
    const ScopedAsyncSignalsBlocked no_signal_frame_on_the_heap;
    blas.dnnl->dnnl_sgemm(ta ? 'T' : 'N', tb ? 'T' : 'N', m, n, k, 1.f, a, lda, b, ldb,
                          accumulate ? 1.f : 0.f, c, ldc);
    return;
  }
#endif
#ifdef FLOWCLAS_OPENBLAS_PATH
  if (blas.sgemm) {
    blas.sgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m,
               n, k, 1.f, a, lda, b, ldb, accumulate ? 1.f : 0.f, c, ldc);
    return;
  }
#endif
  EigenGemm(ta, tb, m, n, k, a, lda, b, ldb, accumulate, c, ldc);  // oneDNN avoided, no OpenBLAS
}
#endif

// Double products have no oneDNN path: OpenBLAS or Eigen.
bool DoubleBlasAvailable() { return GetBlas().dgemm != nullptr; }

#ifdef FLOWCLAS_OPENBLAS_PATH
void BlasGemm(bool ta, bool tb, int64_t m, int64_t n, int64_t k, const double* a, int64_t lda,
              const double* b, int64_t ldb, bool accumulate, double* c, int64_t ldc) {
  GetBlas().dgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m,
                  n, k, 1.0, a, lda, b, ldb, accumulate ? 1.0 : 0.0, c, ldc);
}
#endif

}  // namespace

bool BlasAvailable() { return GetBlas().sgemm != nullptr || UseOneDnn(); }

GemmBackend ActiveGemmBackend() {
  int b = active_backend.load();
  if (b < 0) {
    const int fallback =
        static_cast<int>(BlasAvailable() ? GemmBackend::kBlas : GemmBackend::kEigen);
    active_backend.compare_exchange_strong(b, fallback);  // b holds the winner either way
    b = active_backend.load();
  }
  return static_cast<GemmBackend>(b);
}

void SetGemmBackend(GemmBackend backend) {
  if (backend == GemmBackend::kBlas && !BlasAvailable())
    throw std::invalid_argument(
        "SetGemmBackend: no BLAS (neither oneDNN nor OpenBLAS was found or loaded)");
  active_backend.store(static_cast<int>(backend));
}

const char* GemmBackendName(GemmBackend backend) {
  if (backend == GemmBackend::kEigen) return "eigen";
  return UseOneDnn() ? "onednn" : GetBlas().sgemm ? "openblas" : "eigen";
}

template <typename S>
void Gemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const S* a, int64_t lda,
          const S* b, int64_t ldb, bool accumulate, S* c, int64_t ldc) {
  if (m <= 0 || n <= 0) return;
  if (k <= 0) {  // an empty sum (BLAS would reject lda = 0)
    if (!accumulate)
      for (int64_t i = 0; i < m; ++i) std::fill(c + i * ldc, c + i * ldc + n, S(0));
    return;
  }
#ifdef FLOWCLAS_LIBRARY_GEMM
  if constexpr (std::is_same_v<S, float>) {
    if (ActiveGemmBackend() == GemmBackend::kBlas) {
      BlasGemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, accumulate, c, ldc);
      return;
    }
  }
#endif
#ifdef FLOWCLAS_OPENBLAS_PATH
  if constexpr (std::is_same_v<S, double>) {
    if (ActiveGemmBackend() == GemmBackend::kBlas && DoubleBlasAvailable()) {
      BlasGemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, accumulate, c, ldc);
      return;
    }
  }
#endif
  EigenGemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, accumulate, c, ldc);
}

template <typename S>
void ParallelGemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const S* a,
                  int64_t lda, const S* b, int64_t ldb, bool accumulate, S* c, int64_t ldc) {
  // Below ~1 MFLOP the hand-off costs more than it saves.
  constexpr int64_t kMinParallelWork = int64_t{1} << 19;
  if (NumThreads() == 1 || m * n * k < kMinParallelWork) {
    Gemm(trans_a, trans_b, m, n, k, a, lda, b, ldb, accumulate, c, ldc);
    return;
  }
  // Rows i0..i1 of op(A) start at row i0 of A, or at column i0 when A is stored transposed.
  if (m >= n) {
    ParallelFor(
        m,
        [&](int64_t i0, int64_t i1) {
          Gemm(trans_a, trans_b, i1 - i0, n, k, a + (trans_a ? i0 : i0 * lda), lda, b, ldb,
               accumulate, c + i0 * ldc, ldc);
        },
        8);
  } else {
    ParallelFor(
        n,
        [&](int64_t j0, int64_t j1) {
          Gemm(trans_a, trans_b, m, j1 - j0, k, a, lda, b + (trans_b ? j0 * ldb : j0), ldb,
               accumulate, c + j0, ldc);
        },
        8);
  }
}

#define FLOWCLAS_INSTANTIATE_GEMM(S)                                                              \
  template void Gemm(bool, bool, int64_t, int64_t, int64_t, const S*, int64_t, const S*, int64_t, \
                     bool, S*, int64_t);                                                          \
  template void ParallelGemm(bool, bool, int64_t, int64_t, int64_t, const S*, int64_t, const S*,  \
                             int64_t, bool, S*, int64_t);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_GEMM)

}  // namespace flowclas
