#ifndef FLOWCLAS_GRAPH_OPS_ONEDNN_H_
#define FLOWCLAS_GRAPH_OPS_ONEDNN_H_

// oneDNN (Debian's libdnnl, 2.6), loaded on first use with dlopen: the float GEMM (gemm.cc) and
// the convolution primitives (conv2d_onednn.cc) share this one handle. Internal to graph/ops.
//
// Why dlopen rather than linking: a binary built here still runs, on Eigen and OpenBLAS, where
// the library is not installed, and $FLOWCLAS_SGEMM=openblas keeps it out of the process entirely
// (the sanitizer trees: LeakSanitizer's exit-time tracer crashes now and then in a process that
// has loaded oneDNN's OpenMP runtime, .ci/run).
//
// Three rules every caller keeps:
//   - One OpenMP thread per calling thread (SingleThreadedOneDnn): parallelism comes from
//     ParallelFor (graph/parallel.h), which hands each thread whole outputs, so results never
//     depend on timing or on the thread count.
//   - Asynchronous signals held back while oneDNN code runs (ScopedAsyncSignalsBlocked below).
//   - Nothing of oneDNN's in a public header: callers outside graph/ops see Gemm and Conv2d only.

#include <csignal>

#ifdef FLOWCLAS_DNNL_PATH
#include <oneapi/dnnl/dnnl.h>  // for the function types only: the library is dlopen()ed

// Every oneDNN function this project calls, looked up by name when the library loads.
#define FLOWCLAS_ONEDNN_FUNCTIONS(X)             \
  X(dnnl_sgemm)                                  \
  X(dnnl_engine_create)                          \
  X(dnnl_stream_create)                          \
  X(dnnl_stream_wait)                            \
  X(dnnl_memory_desc_init_by_tag)                \
  X(dnnl_memory_desc_init_by_strides)            \
  X(dnnl_memory_desc_get_size)                   \
  X(dnnl_memory_desc_equal)                      \
  X(dnnl_memory_create)                          \
  X(dnnl_memory_destroy)                         \
  X(dnnl_convolution_forward_desc_init)          \
  X(dnnl_convolution_backward_weights_desc_init) \
  X(dnnl_primitive_attr_create)                  \
  X(dnnl_primitive_attr_destroy)                 \
  X(dnnl_primitive_attr_set_scratchpad_mode)     \
  X(dnnl_primitive_desc_create)                  \
  X(dnnl_primitive_desc_destroy)                 \
  X(dnnl_primitive_desc_query)                   \
  X(dnnl_primitive_desc_query_md)                \
  X(dnnl_reorder_primitive_desc_create)          \
  X(dnnl_primitive_create)                       \
  X(dnnl_primitive_destroy)                      \
  X(dnnl_primitive_execute)

namespace flowclas {

struct OneDnn {
#define FLOWCLAS_ONEDNN_DECLARE(name) decltype(&::name) name = nullptr;
  FLOWCLAS_ONEDNN_FUNCTIONS(FLOWCLAS_ONEDNN_DECLARE)
#undef FLOWCLAS_ONEDNN_DECLARE
  void (*omp_set_num_threads)(int) = nullptr;  // oneDNN's OpenMP runtime (libgomp)
  dnnl_engine_t engine = nullptr;              // the CPU engine, created once
};

// The loaded library, or nullptr: not installed where it was at build time, a symbol missing, or
// $FLOWCLAS_SGEMM=openblas. Loads on the first call (thread-safe).
const OneDnn* LoadedOneDnn();

// Call before any oneDNN code on this thread: one OpenMP thread per calling thread (once per
// thread; later calls cost a thread_local read).
void SingleThreadedOneDnn(const OneDnn& dnnl);

}  // namespace flowclas
#endif  // FLOWCLAS_DNNL_PATH

namespace flowclas {

// Holds back asynchronous signals on this thread for its lifetime; a signal that arrives meanwhile
// stays pending and is handled, on the thread's own stack, when the destructor restores the mask.
// Why: oneDNN's JIT kernels (Debian's 2.6.3: the "nocopy" xbyak_gemm of jit_avx512_common_gemm_f32
// and jit_avx_gemm_f32, among others) point rsp at a malloc()ed workspace while they run, whenever
// their block of K exceeds 84 (AVX-512) or 252 (AVX2): the forward products of the flow's 3x3
// convolutions, for one. Linux writes a signal's frame just below rsp, so a handler that runs on
// this thread then (flowclas_train's SIGINT/SIGTERM, a profiler's SIGPROF) overwrites the heap
// chunks before the workspace: glibc's "corrupted size vs. prev_size" a few frees later, the
// interrupted runs of docs/robustness.md. Synchronous faults (SIGSEGV, ...) stay unblocked:
// blocking them does not defer them, it only kills the process without its handler. Two
// rt_sigprocmask calls: 2-3.5 us on this VM, so callers hold one guard over a whole task.
class ScopedAsyncSignalsBlocked {
 public:
  ScopedAsyncSignalsBlocked();
  ~ScopedAsyncSignalsBlocked();
  ScopedAsyncSignalsBlocked(const ScopedAsyncSignalsBlocked&) = delete;
  ScopedAsyncSignalsBlocked& operator=(const ScopedAsyncSignalsBlocked&) = delete;

 private:
  sigset_t saved_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_ONEDNN_H_
